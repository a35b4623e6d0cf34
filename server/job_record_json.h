#pragma once
// How a job's artifact list and level table are kept in a job store's text columns (JSON), the
// same in every store (server/sqlite_job_store.cpp, server/pg_job_store.cpp). Malformed text
// reads as empty.
#include <string>
#include <vector>

#include "server/job_record.h"

namespace scanrig::service {

std::string artifacts_to_json(const std::vector<ArtifactRecord>& artifacts);
std::vector<ArtifactRecord> artifacts_from_json(const std::string& text);
std::string levels_to_json(const std::vector<LevelRecord>& levels);
std::vector<LevelRecord> levels_from_json(const std::string& text);

}  // namespace scanrig::service
