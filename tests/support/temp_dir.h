// A fresh directory under the test temp dir, removed with its contents.
#ifndef CRIRL_TESTS_SUPPORT_TEMP_DIR_H_
#define CRIRL_TESTS_SUPPORT_TEMP_DIR_H_

#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <string>

#include "gtest/gtest.h"

namespace crirl::testutil {

class TempDir {
 public:
  // `prefix` names the directory (e.g. the test suite), for debugging.
  explicit TempDir(const std::string& prefix = "crirl_test") {
    static std::atomic<int> counter{0};
    path_ = std::filesystem::path(::testing::TempDir()) /
            (prefix + "_" + std::to_string(getpid()) + "_" + std::to_string(counter++));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  std::string File(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

// `name` in a directory of this process's own, removed at exit: for the
// files of tests that share one name per test binary (a name right under the
// test temp dir is rewritten by another run of the same test on the host).
inline std::string ProcessTempFile(const std::string& name) {
  static const TempDir dir("crirl_files");
  return dir.File(name);
}

}  // namespace crirl::testutil

#endif  // CRIRL_TESTS_SUPPORT_TEMP_DIR_H_
