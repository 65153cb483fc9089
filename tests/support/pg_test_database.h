// A fresh, empty database on the test PostgreSQL server that the CTest
// fixture `postgres` starts (tests/support/postgres.sh; the state directory
// reaches the tests in CRIRL_PG_STATE_DIR). When no server can be had, says
// why, for GTEST_SKIP.
#ifndef CRIRL_TESTS_SUPPORT_PG_TEST_DATABASE_H_
#define CRIRL_TESTS_SUPPORT_PG_TEST_DATABASE_H_

#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <fstream>
#include <pqxx/pqxx>
#include <sstream>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"

namespace crirl::testutil {

struct PgTestDatabase {
  std::string dsn;   // empty when skipped
  std::string skip;  // why there is no database
};

inline std::string ReadPgStateFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) return "";
  std::stringstream ss;
  ss << in.rdbuf();
  return std::string(absl::StripAsciiWhitespace(ss.str()));
}

// Creates database crirl_<pid>_<n>_<name> and returns its DSN.
inline PgTestDatabase NewPgTestDatabase(const std::string& name) {
  const char* state = std::getenv("CRIRL_PG_STATE_DIR");
  if (state == nullptr || *state == '\0') {
    return {"", "CRIRL_PG_STATE_DIR is not set: run this test through ctest, whose fixture "
                "`postgres` starts a PostgreSQL server"};
  }
  if (std::string why = ReadPgStateFile(absl::StrCat(state, "/skipped")); !why.empty()) {
    return {"", "no PostgreSQL for the tests: " + why};
  }
  const std::string admin_dsn = ReadPgStateFile(absl::StrCat(state, "/dsn"));
  if (admin_dsn.empty()) {
    return {"", absl::StrCat("no PostgreSQL for the tests: ", state,
                             "/dsn is missing (did the fixture postgres.start fail?)")};
  }
  static std::atomic<int> counter{0};
  std::string db = absl::StrCat("crirl_", getpid(), "_", counter++, "_", name);
  for (char& c : db) {
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  }
  for (char& c : db) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (db.size() > 60) db.resize(60);
  pqxx::connection admin(admin_dsn);
  pqxx::nontransaction txn(admin);
  txn.exec0("DROP DATABASE IF EXISTS " + db);
  txn.exec0("CREATE DATABASE " + db);
  std::string dsn = admin_dsn;
  dsn.resize(dsn.rfind('/'));
  return {absl::StrCat(dsn, "/", db), ""};
}

}  // namespace crirl::testutil

#endif  // CRIRL_TESTS_SUPPORT_PG_TEST_DATABASE_H_
