#pragma once
// The job store contract is tested against every store: each test of a suite instantiated
// with StoreKinds() runs on SQLite in a temporary folder and on a fresh database of a real
// PostgreSQL server started for the test process (support/throwaway_postgres.h).
#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <string>

#include "server/job_store.h"
#include "server/pg_job_store.h"
#include "server/sqlite_job_store.h"
#include "support/throwaway_postgres.h"

namespace scanrig::service {

/// The test-name suffix of a store kind (gtest's instantiation name generator).
inline std::string StoreKindName(const ::testing::TestParamInfo<std::string>& kind) {
  return kind.param;
}

inline auto StoreKinds() {
  return ::testing::Values(std::string("sqlite"), std::string("postgres"));
}

/// A fresh, empty store of `kind`: SQLite at dir/jobs.db, or a new PostgreSQL database; empty
/// with `*skip` set when PostgreSQL cannot run here.
inline std::unique_ptr<JobStore> open_fresh_store(const std::string& kind,
                                                  const std::filesystem::path& dir,
                                                  std::string* skip,
                                                  std::string* conninfo = nullptr) {
  if (kind == "sqlite") {
    auto s = std::make_unique<SqliteJobStore>();
    const Status opened = s->open((dir / "jobs.db").string());
    EXPECT_TRUE(opened.ok()) << opened;
    return s;
  }
  auto& pg = testing::ThrowawayPostgres::shared();
  if (!pg.ok()) {
    *skip = pg.why();
    return nullptr;
  }
  const std::string db = pg.create_database();
  EXPECT_FALSE(db.empty()) << "CREATE DATABASE on the throwaway server";
  if (conninfo != nullptr) *conninfo = pg.conninfo(db);
  auto s = std::make_unique<PgJobStore>();
  const Status opened = s->open(pg.conninfo(db));
  EXPECT_TRUE(opened.ok()) << opened;
  return s;
}

}  // namespace scanrig::service
