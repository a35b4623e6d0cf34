#pragma once
// The CLI's service commands without the command-line parsing: each call talks to a front end
// (deadline on every call, retry only on UNAVAILABLE), prints its result, and returns the
// exit code of client/command.h (0 ok, 1 failed, 3 server unreachable, 4 job cancelled).
// Errors are one line on stderr: "scanrig <command>: <what went wrong>".
//
//   ServiceEndpoint ep{.server = "127.0.0.1:7443", .token = token};
//   int code = submit_job(ep, {.scan_path = "scan.drc", .landmarks_path = "lm.json"}, true);
#include <string>

#include "proto/contract/job_contract.h"

namespace scanrig::cli {

struct ServiceEndpoint {
  std::string server = "127.0.0.1:7443";  ///< host:port of the front end
  std::string token;                      ///< bearer token
  std::string tls_ca_file;                ///< PEM root certificate; "" = plaintext
  int timeout_seconds = 30;               ///< deadline of each unary call
};

struct SubmitArgs {
  std::string scan_path;       ///< .drc sent as is; .ply / .obj are Draco-encoded first
  std::string landmarks_path;  ///< landmark JSON
  std::string template_name = std::string(service::kDefaultTemplate);
  std::string settings_path;    ///< optional settings JSON
  std::string idempotency_key;  ///< "" = a fresh random key (so retries are deduplicated)
};

int submit_job(const ServiceEndpoint& ep, const SubmitArgs& args, bool wait);
int job_status(const ServiceEndpoint& ep, const std::string& job_id);
int watch_job(const ServiceEndpoint& ep, const std::string& job_id);
/// `state` is "" or a state name (queued, running, succeeded, failed, cancelled).
int list_jobs(const ServiceEndpoint& ep, const std::string& state, int limit);
int cancel_job(const ServiceEndpoint& ep, const std::string& job_id);
/// Operators: deletes the scans and artifacts of every finished job of `tenant` now.
int erase_tenant(const ServiceEndpoint& ep, const std::string& tenant);
/// Downloads every artifact into out_dir, verifying size and SHA-256.
int fetch_job(const ServiceEndpoint& ep, const std::string& job_id, const std::string& out_dir);

}  // namespace scanrig::cli
