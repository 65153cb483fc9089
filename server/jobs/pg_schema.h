// The PostgreSQL store's schema: its migrations (applied in order by
// PgJobStore::Open under an advisory lock) and the statements prepared on
// every pooled connection. Private to server/jobs.
#ifndef CRIRL_SERVER_JOBS_PG_SCHEMA_H_
#define CRIRL_SERVER_JOBS_PG_SCHEMA_H_

#include <cstddef>
#include <cstdint>

namespace crirl::jobs::pg_internal {

// Transaction-scoped advisory lock key serialising migrations ("crirl").
extern const int64_t kMigrationLockKey;
// Migration N (1-based) is kMigrations[N - 1] (PgJobStore::kSchemaVersion of
// them); never edit a released one, append a new one and raise
// kSchemaVersion.
extern const char* const kMigrations[];

struct PgStatement {
  const char* name;
  const char* sql;
};
// Prepared on every pooled connection. Scoped statements take ($all,
// $tenant) and match every tenant's rows when $all is true.
extern const PgStatement kStatements[];
extern const size_t kNumStatements;

}  // namespace crirl::jobs::pg_internal

#endif  // CRIRL_SERVER_JOBS_PG_SCHEMA_H_
