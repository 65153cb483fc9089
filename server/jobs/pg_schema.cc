#include "server/jobs/pg_schema.h"

#include "server/jobs/pg_job_store.h"

namespace crirl::jobs::pg_internal {


// Transaction-scoped advisory lock key serialising migrations ("crirl").
const int64_t kMigrationLockKey = 0x637269726c;

// Migration N (1-based) is kMigrations[N - 1]; never edit a released one,
// append a new one and raise kSchemaVersion.
const char* const kMigrations[] = {
    R"sql(
      CREATE TABLE datasets (
        id TEXT PRIMARY KEY,
        tenant TEXT NOT NULL DEFAULT '',
        info BYTEA NOT NULL,
        size_bytes BIGINT NOT NULL,
        num_chunks INTEGER NOT NULL,
        created TIMESTAMPTZ NOT NULL DEFAULT now()
      );
      CREATE TABLE dataset_chunks (
        dataset_id TEXT NOT NULL REFERENCES datasets (id) ON DELETE CASCADE,
        idx INTEGER NOT NULL,
        data BYTEA NOT NULL,
        PRIMARY KEY (dataset_id, idx)
      );
      CREATE TABLE jobs (
        id TEXT PRIMARY KEY,
        tenant TEXT NOT NULL DEFAULT '',
        request_id TEXT UNIQUE,
        dataset_id TEXT NOT NULL,
        state INTEGER NOT NULL,
        attempts INTEGER NOT NULL DEFAULT 0,
        info BYTEA NOT NULL,
        lease_owner TEXT,
        lease_token BIGINT,
        lease_expires TIMESTAMPTZ
      );
      CREATE INDEX jobs_by_state ON jobs (state, id);
      CREATE INDEX jobs_by_dataset ON jobs (dataset_id, state);
      CREATE TABLE events (
        job_id TEXT NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
        seq BIGINT NOT NULL,
        event BYTEA NOT NULL,
        PRIMARY KEY (job_id, seq)
      );
      CREATE TABLE results (
        job_id TEXT PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
        result BYTEA NOT NULL
      );
      CREATE SEQUENCE lease_tokens;
    )sql",
    // 2: tenants. Datasets are keyed by (tenant, id) (each tenant's upload
    // is its own row and chunks, as in the SQLite store) and request ids are
    // unique per tenant; existing rows belong to tenant ''.
    R"sql(
      ALTER TABLE dataset_chunks DROP CONSTRAINT dataset_chunks_dataset_id_fkey;
      ALTER TABLE dataset_chunks DROP CONSTRAINT dataset_chunks_pkey;
      ALTER TABLE dataset_chunks ADD COLUMN tenant TEXT NOT NULL DEFAULT '';
      ALTER TABLE dataset_chunks ADD PRIMARY KEY (tenant, dataset_id, idx);
      ALTER TABLE datasets DROP CONSTRAINT datasets_pkey;
      ALTER TABLE datasets ADD PRIMARY KEY (tenant, id);
      ALTER TABLE dataset_chunks ADD FOREIGN KEY (tenant, dataset_id)
        REFERENCES datasets (tenant, id) ON DELETE CASCADE;
      CREATE INDEX datasets_by_id ON datasets (id, tenant);
      ALTER TABLE jobs DROP CONSTRAINT jobs_request_id_key;
      ALTER TABLE jobs ADD CONSTRAINT jobs_tenant_request_id_key UNIQUE (tenant, request_id);
      CREATE INDEX jobs_by_tenant ON jobs (tenant, id);
    )sql",
};
static_assert(sizeof(kMigrations) / sizeof(kMigrations[0]) == PgJobStore::kSchemaVersion);

// Prepared on every pooled connection.
// Scoped statements take ($all, $tenant) and match every tenant's rows when
// $all is true.
const PgStatement kStatements[] = {
    {"put_dataset",
     "INSERT INTO datasets (tenant, id, info, size_bytes, num_chunks) VALUES ($1, $2, $3, $4, 0) "
     "ON CONFLICT (tenant, id) DO NOTHING"},
    {"set_chunks", "UPDATE datasets SET num_chunks = $3 WHERE tenant = $1 AND id = $2"},
    {"put_chunk",
     "INSERT INTO dataset_chunks (tenant, dataset_id, idx, data) VALUES ($1, $2, $3, $4)"},
    {"get_chunk",
     "SELECT data FROM dataset_chunks WHERE tenant = $1 AND dataset_id = $2 AND idx = $3"},
    {"get_dataset_info",
     "SELECT info, num_chunks, tenant FROM datasets WHERE id = $1 AND ($2 OR tenant = $3) "
     "ORDER BY tenant LIMIT 1"},
    {"list_datasets",
     "SELECT info FROM datasets WHERE (id, tenant) > ($1, $5) AND ($2 OR tenant = $3) "
     "ORDER BY id, tenant LIMIT $4"},
    {"lock_dataset",
     "SELECT 1 FROM datasets WHERE id = $1 AND ($2 OR tenant = $3) FOR UPDATE"},
    {"active_jobs_of_dataset",
     "SELECT COUNT(*), MIN(id) FROM jobs WHERE dataset_id = $1 AND state IN ($2, $3) "
     "AND ($4 OR tenant = $5)"},
    {"delete_dataset", "DELETE FROM datasets WHERE id = $1 AND ($2 OR tenant = $3)"},
    {"put_job",
     "INSERT INTO jobs (id, tenant, request_id, dataset_id, state, attempts, info) "
     "VALUES ($1, $2, NULLIF($3, ''), $4, $5, $6, $7) "
     "ON CONFLICT (id) DO UPDATE SET tenant = excluded.tenant, request_id = excluded.request_id, "
     "dataset_id = excluded.dataset_id, state = excluded.state, "
     "attempts = excluded.attempts, info = excluded.info"},
    {"insert_job",
     "INSERT INTO jobs (id, tenant, request_id, dataset_id, state, attempts, info) "
     "VALUES ($1, $2, NULLIF($3, ''), $4, $5, $6, $7)"},
    {"get_job", "SELECT info FROM jobs WHERE id = $1"},
    {"lock_job",
     "SELECT info, COALESCE(lease_token, 0), "
     "lease_expires IS NULL OR lease_expires <= clock_timestamp() "
     "FROM jobs WHERE id = $1 FOR UPDATE"},
    {"write_job",
     "UPDATE jobs SET state = $2, attempts = $3, info = $4, "
     "lease_owner = CASE WHEN $5 THEN lease_owner END, "
     "lease_token = CASE WHEN $5 THEN lease_token END, "
     "lease_expires = CASE WHEN $5 THEN lease_expires END WHERE id = $1"},
    {"find_job_by_request", "SELECT info FROM jobs WHERE tenant = $1 AND request_id = $2"},
    {"list_jobs",
     "SELECT info FROM jobs WHERE id > $1 AND ($2 = 0 OR state = $2) "
     "AND ($3 = '' OR dataset_id = $3) AND ($4 OR tenant = $5) ORDER BY id LIMIT $6"},
    {"delete_job", "DELETE FROM jobs WHERE id = $1"},
    {"last_seq", "SELECT COALESCE(MAX(seq), 0) FROM events WHERE job_id = $1"},
    {"insert_event", "INSERT INTO events (job_id, seq, event) VALUES ($1, $2, $3)"},
    {"list_events", "SELECT event FROM events WHERE job_id = $1 AND seq > $2 ORDER BY seq"},
    {"put_result",
     "INSERT INTO results (job_id, result) VALUES ($1, $2) "
     "ON CONFLICT (job_id) DO UPDATE SET result = excluded.result"},
    {"get_result", "SELECT result FROM results WHERE job_id = $1"},
    {"claim_next",
     "SELECT id, info FROM jobs WHERE state = $1 ORDER BY id LIMIT 1 FOR UPDATE SKIP LOCKED"},
    {"take_lease",
     "UPDATE jobs SET state = $2, attempts = $3, info = $4, lease_owner = $5, "
     "lease_token = nextval('lease_tokens'), "
     "lease_expires = clock_timestamp() + $6 * interval '1 microsecond' "
     "WHERE id = $1 RETURNING lease_token"},
    {"renew_lease",
     "UPDATE jobs SET lease_expires = clock_timestamp() + $3 * interval '1 microsecond' "
     "WHERE id = $1 AND lease_token = $2 AND state = $4 AND lease_expires > clock_timestamp() "
     "RETURNING info"},
    {"expired_leases",
     "SELECT id, COALESCE(lease_token, 0) FROM jobs WHERE state = $1 "
     "AND (lease_expires IS NULL OR lease_expires <= clock_timestamp()) ORDER BY id LIMIT $2"},
    {"count_jobs", "SELECT state, COUNT(*) FROM jobs GROUP BY state"},
};

const size_t kNumStatements = sizeof(kStatements) / sizeof(kStatements[0]);

}  // namespace crirl::jobs::pg_internal
