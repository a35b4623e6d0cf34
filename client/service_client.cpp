#include "client/service_client.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include "client/command.h"
#include "core/file_io.h"
#include "io/draco_io.h"
#include "io/mesh_file.h"
#include "proto/contract/ids.h"
#include "proto/contract/level_report_proto.h"
#include "proto/contract/sha256.h"
#include "proto/rpc_util.h"
#include "scanrig/v1/job_service.grpc.pb.h"

namespace scanrig::cli {
namespace {

namespace fs = std::filesystem;
namespace v1 = scanrig::v1;
using std::chrono::milliseconds;
using std::chrono::seconds;

int print_error(const char* command, const std::string& message, int code) {
  std::fprintf(stderr, "scanrig %s: %s\n", command, message.c_str());
  return code;
}

int rpc_error(const char* command, const grpc::Status& s) {
  const auto code = s.error_code();
  const bool unreachable =
      code == grpc::StatusCode::UNAVAILABLE || code == grpc::StatusCode::DEADLINE_EXCEEDED;
  return print_error(command, rpc::code_name(code) + ": " + s.error_message(),
                     unreachable ? kExitUnavailable : kExitFailed);
}

rpc::CallOptions call_options(const ServiceEndpoint& ep, milliseconds timeout = milliseconds(0)) {
  rpc::CallOptions o;
  o.token = ep.token;
  o.timeout = timeout.count() > 0 ? timeout : milliseconds(ep.timeout_seconds * 1000);
  return o;
}

std::unique_ptr<v1::JobService::Stub> stub_for(const ServiceEndpoint& ep) {
  return v1::JobService::NewStub(rpc::make_channel(ep.server, ep.tls_ca_file));
}

std::string lower_state(v1::JobState s) {
  std::string name = v1::JobState_Name(s);
  if (name.rfind("JOB_STATE_", 0) == 0) name = name.substr(10);
  return name;
}

bool terminal(v1::JobState s) {
  return s == v1::JOB_STATE_SUCCEEDED || s == v1::JOB_STATE_FAILED || s == v1::JOB_STATE_CANCELLED;
}

int exit_for(const v1::Job& job) {
  switch (job.state()) {
    case v1::JOB_STATE_SUCCEEDED:
      return kExitOk;
    case v1::JOB_STATE_CANCELLED:
      return kExitCancelled;
    case v1::JOB_STATE_FAILED:
      return kExitFailed;
    default:
      return kExitOk;
  }
}

void print_job(const v1::Job& j) {
  std::printf("%s  %s  attempt %d/%d  template %s  scan %lld bytes\n", j.job_id().c_str(),
              lower_state(j.state()).c_str(), j.attempt(), j.max_attempts(),
              j.template_name().c_str(), static_cast<long long>(j.scan_size()));
  if (!j.progress().stage().empty() && !terminal(j.state())) {
    std::printf("  progress: %s %.0f%% %s\n", j.progress().stage().c_str(),
                100.0 * j.progress().fraction(), j.progress().message().c_str());
  }
  if (j.has_error() && !j.error().code().empty()) {
    std::printf("  error: %s: %s\n", j.error().code().c_str(), j.error().message().c_str());
  }
  for (const auto& a : j.artifacts()) {
    std::printf("  artifact %-32s %10lld bytes  sha256 %s\n", a.name().c_str(),
                static_cast<long long>(a.size()), a.sha256().substr(0, 16).c_str());
  }
  if (j.levels_size() > 0) {
    std::printf("  %-9s %10s %10s %14s %14s %12s %14s %14s %12s %12s\n", "level", "vertices",
                "triangles", "fwd rms (mm)", "obs rms (mm)", "over holes", "bwd rms (mm)",
                "hausdorff (mm)", "cover 1mm", "cover 5mm");
  }
  for (const auto& l : j.levels()) {
    const service::LevelReportRow row = service::from_proto(l);
    std::string name = row.name;
    if (name.empty()) name.append("L").append(std::to_string(row.level));
    // Coverage: share of the scan's area within 1 / 5 mm of the level (absent: an older worker).
    auto percent = [](double f) {
      if (std::isnan(f)) return std::string("-");
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.2f %%", 100 * f);
      return std::string(buf);
    };
    // obs: reconstruction -> scan where the scan has surface (absent: an older worker).
    std::printf("  %-9s %10.0f %10.0f %14.3f %14.3f %12s %14.3f %14.3f %12s %12s\n", name.c_str(),
                row.vertices(), row.triangles(), 1e3 * row.forward_rms_m(),
                1e3 * row.forward_observed_rms_m(), percent(row.forward_over_holes()).c_str(),
                1e3 * row.backward_rms_m(), 1e3 * row.hausdorff_m(),
                percent(row.coverage_1mm()).c_str(), percent(row.coverage_5mm()).c_str());
  }
}

// Follows a job until a terminal state; reconnects on UNAVAILABLE (a restarted front end).
int follow(const ServiceEndpoint& ep, const std::string& job_id, FILE* out, const char* command,
           v1::Job* last) {
  auto stub = stub_for(ep);
  const bool tty = isatty(fileno(out));
  int retries = 0;
  std::string last_line;
  while (true) {
    grpc::ClientContext ctx;
    rpc::prepare(ctx, call_options(ep, milliseconds(24 * 3600 * 1000)));
    v1::WatchJobRequest request;
    request.set_job_id(job_id);
    auto reader = stub->WatchJob(&ctx, request);
    v1::Job job;
    while (reader->Read(&job)) {
      retries = 0;
      *last = job;
      std::string line = lower_state(job.state());
      if (job.state() == v1::JOB_STATE_RUNNING) {
        line += " attempt " + std::to_string(job.attempt()) + " " + job.progress().stage();
        if (tty) {
          const int width = 30;
          const int filled = static_cast<int>(job.progress().fraction() * width + 0.5);
          line += " [" + std::string(static_cast<size_t>(filled), '#') +
                  std::string(static_cast<size_t>(width - filled), '.') + "] ";
        } else {
          line += " ";
        }
        char pct[16];
        std::snprintf(pct, sizeof pct, "%.0f%%", 100.0 * job.progress().fraction());
        line += pct;
        if (!job.progress().message().empty()) line += " " + job.progress().message();
      } else if (job.has_error() && !job.error().code().empty()) {
        line += " (" + job.error().code() + ": " + job.error().message() + ")";
      }
      if (line != last_line) {
        if (tty) {
          std::fprintf(out, "\r\033[K%s: %s", job_id.c_str(), line.c_str());
        } else {
          std::fprintf(out, "%s: %s\n", job_id.c_str(), line.c_str());
        }
        std::fflush(out);
        last_line = line;
      }
      if (terminal(job.state())) {
        if (tty) std::fprintf(out, "\n");
        return exit_for(job);
      }
    }
    const grpc::Status st = reader->Finish();
    if (st.ok()) continue;  // the server ended the stream early (max_watch_ms): watch again
    if (st.error_code() == grpc::StatusCode::UNAVAILABLE && retries < 30) {
      std::this_thread::sleep_for(rpc::backoff_delay(std::min(retries++, 4), call_options(ep)) +
                                  milliseconds(200));
      continue;
    }
    if (tty) std::fprintf(out, "\n");
    return rpc_error(command, st);
  }
}

// A .ply or .obj scan is read (with every check of io/) and Draco-encoded into a temporary
// file, so the service always receives Draco; a .drc is sent as it is.
StatusOr<std::string> draco_scan_path(const std::string& path, std::string* temporary) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  if (ext == ".drc") return path;
  if (ext != ".ply" && ext != ".obj") {
    return absl::InvalidArgumentError("scan " + path + " must be .drc, .ply or .obj");
  }
  SCANRIG_ASSIGN_OR_RETURN(const Scan scan, read_scan(path));
  SCANRIG_ASSIGN_OR_RETURN(const std::string bytes,
                           scan.is_mesh() ? encode_draco(scan.mesh) : encode_draco(scan.cloud));
  std::string name = (fs::temp_directory_path() / "scanrig-submit-XXXXXX").string();
  const int fd = ::mkstemp(name.data());
  if (fd < 0) return absl::InternalError("cannot create a temporary file for the Draco scan");
  ::close(fd);
  *temporary = name;  // removed by the caller whatever happens next
  SCANRIG_RETURN_IF_ERROR(write_file(name, bytes));
  return name;
}

}  // namespace

int submit_job(const ServiceEndpoint& ep, const SubmitArgs& original_args, bool wait) {
  const char* cmd = "submit";
  std::string temporary;
  const StatusOr<std::string> drc = draco_scan_path(original_args.scan_path, &temporary);
  if (!drc.ok()) return print_error(cmd, std::string(drc.status().message()), kExitFailed);
  struct RemoveTemporary {
    const std::string& path;
    ~RemoveTemporary() {
      std::error_code ignored;
      if (!path.empty()) fs::remove(path, ignored);
    }
  } remove_temporary{temporary};
  SubmitArgs args = original_args;
  args.scan_path = *drc;
  std::error_code ec;
  const auto size = fs::file_size(args.scan_path, ec);
  if (ec) return print_error(cmd, "cannot read scan " + args.scan_path, kExitFailed);
  auto digest = service::sha256_of_file(args.scan_path);
  if (!digest.ok()) return print_error(cmd, std::string(digest.status().message()), kExitFailed);
  v1::SubmitJobRequest header;
  auto* h = header.mutable_header();
  StatusOr<std::string> text = read_file(args.landmarks_path);
  if (!text.ok()) {
    return print_error(cmd, "cannot read landmarks " + args.landmarks_path, kExitFailed);
  }
  h->set_landmarks_json(*text);
  if (!args.settings_path.empty()) {
    text = read_file(args.settings_path);
    if (!text.ok()) {
      return print_error(cmd, "cannot read settings " + args.settings_path, kExitFailed);
    }
    h->set_settings_json(*text);
  }
  h->set_template_name(args.template_name);
  h->set_scan_size(static_cast<int64_t>(size));
  h->set_scan_sha256(digest->value());
  h->set_idempotency_key(args.idempotency_key.empty() ? "cli-" + service::random_hex(12)
                                                      : args.idempotency_key);
  auto stub = stub_for(ep);
  v1::SubmitJobResponse response;
  // Long enough for the upload: the base deadline plus 1 s per MiB.
  const auto timeout = milliseconds(ep.timeout_seconds * 1000 + static_cast<int64_t>(size >> 10));
  const grpc::Status st = rpc::with_retry(
      [&](grpc::ClientContext& ctx) {
        auto writer = stub->SubmitJob(&ctx, &response);
        bool ok = writer->Write(header);
        std::ifstream in(args.scan_path, std::ios::binary);
        std::string buffer(service::kChunkBytes, '\0');
        v1::SubmitJobRequest chunk;
        while (ok && in) {
          in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
          const auto n = static_cast<size_t>(in.gcount());
          if (n == 0) break;
          chunk.set_chunk(buffer.data(), n);
          ok = writer->Write(chunk);
        }
        writer->WritesDone();
        return writer->Finish();
      },
      call_options(ep, timeout));
  if (!st.ok()) return rpc_error(cmd, st);
  std::printf("%s\n", response.job().job_id().c_str());
  std::fflush(stdout);
  if (!wait) return kExitOk;
  v1::Job last = response.job();
  const int code = follow(ep, response.job().job_id(), stderr, cmd, &last);
  if (code == kExitUnavailable) return code;
  print_job(last);
  return code;
}

int job_status(const ServiceEndpoint& ep, const std::string& job_id) {
  auto stub = stub_for(ep);
  v1::GetJobRequest request;
  request.set_job_id(job_id);
  v1::Job job;
  const grpc::Status st =
      rpc::with_retry([&](grpc::ClientContext& ctx) { return stub->GetJob(&ctx, request, &job); },
                      call_options(ep));
  if (!st.ok()) return rpc_error("status", st);
  print_job(job);
  return kExitOk;
}

int watch_job(const ServiceEndpoint& ep, const std::string& job_id) {
  v1::Job last;
  return follow(ep, job_id, stdout, "watch", &last);
}

int list_jobs(const ServiceEndpoint& ep, const std::string& state, int limit) {
  v1::ListJobsRequest request;
  if (!state.empty()) {
    std::string name = "JOB_STATE_" + state;
    std::transform(name.begin(), name.end(), name.begin(), ::toupper);
    v1::JobState s;
    if (!v1::JobState_Parse(name, &s)) {
      return print_error(
          "list", "unknown state '" + state + "' (queued, running, succeeded, failed, cancelled)",
          kExitUsage);
    }
    request.set_state(s);
  }
  auto stub = stub_for(ep);
  int shown = 0;
  while (shown < limit) {
    request.set_page_size(std::min(limit - shown, 1000));
    v1::ListJobsResponse page;
    const grpc::Status st = rpc::with_retry(
        [&](grpc::ClientContext& ctx) { return stub->ListJobs(&ctx, request, &page); },
        call_options(ep));
    if (!st.ok()) return rpc_error("list", st);
    for (const auto& j : page.jobs()) {
      std::printf("%s  %-9s  attempt %d/%d  %s\n", j.job_id().c_str(),
                  lower_state(j.state()).c_str(), j.attempt(), j.max_attempts(),
                  j.template_name().c_str());
      ++shown;
    }
    if (page.next_page_token().empty()) break;
    request.set_page_token(page.next_page_token());
  }
  return kExitOk;
}

int cancel_job(const ServiceEndpoint& ep, const std::string& job_id) {
  auto stub = stub_for(ep);
  v1::CancelJobRequest request;
  request.set_job_id(job_id);
  v1::CancelJobResponse response;
  const grpc::Status st = rpc::with_retry(
      [&](grpc::ClientContext& ctx) { return stub->CancelJob(&ctx, request, &response); },
      call_options(ep));
  if (!st.ok()) return rpc_error("cancel", st);
  if (response.was_terminal()) {
    std::printf("%s was already %s; nothing cancelled\n", job_id.c_str(),
                lower_state(response.job().state()).c_str());
    return exit_for(response.job()) == kExitCancelled ? kExitOk : kExitFailed;
  }
  std::printf("%s cancelled\n", job_id.c_str());
  return kExitOk;
}

int erase_tenant(const ServiceEndpoint& ep, const std::string& tenant) {
  auto stub = stub_for(ep);
  v1::EraseTenantFilesRequest request;
  request.set_tenant(tenant);
  v1::EraseTenantFilesResponse response;
  const grpc::Status st = rpc::with_retry(
      [&](grpc::ClientContext& ctx) { return stub->EraseTenantFiles(&ctx, request, &response); },
      call_options(ep));
  if (!st.ok()) return rpc_error("erase-tenant", st);
  std::printf(
      "tenant %s: scans and artifacts of %lld finished job(s) deleted; %lld blob(s) (%lld bytes) "
      "removed, %lld too recent left to the storage sweep; %lld job(s) not finished left as "
      "they are\n",
      tenant.c_str(), static_cast<long long>(response.jobs_erased()),
      static_cast<long long>(response.blobs_deleted()),
      static_cast<long long>(response.bytes_freed()),
      static_cast<long long>(response.blobs_spared_recent()),
      static_cast<long long>(response.jobs_live()));
  return kExitOk;
}

int fetch_job(const ServiceEndpoint& ep, const std::string& job_id, const std::string& out_dir) {
  const char* cmd = "fetch";
  auto stub = stub_for(ep);
  v1::GetJobRequest get;
  get.set_job_id(job_id);
  v1::Job job;
  grpc::Status st = rpc::with_retry(
      [&](grpc::ClientContext& ctx) { return stub->GetJob(&ctx, get, &job); }, call_options(ep));
  if (!st.ok()) return rpc_error(cmd, st);
  if (job.state() != v1::JOB_STATE_SUCCEEDED) {
    return print_error(cmd, job_id + " is " + lower_state(job.state()) + "; nothing to fetch",
                       job.state() == v1::JOB_STATE_CANCELLED ? kExitCancelled : kExitFailed);
  }
  std::error_code ec;
  const fs::path root = fs::absolute(out_dir);
  for (const auto& a : job.artifacts()) {
    const fs::path dest = (root / a.name()).lexically_normal();
    if (dest.string().rfind(root.lexically_normal().string(), 0) != 0) {
      return print_error(cmd, "artifact name '" + a.name() + "' escapes the output folder",
                         kExitFailed);
    }
    fs::create_directories(dest.parent_path(), ec);
    const std::string temp = dest.string() + ".part";
    v1::GetArtifactRequest request;
    request.set_job_id(job_id);
    request.set_name(a.name());
    st = rpc::with_retry(
        [&](grpc::ClientContext& ctx) {
          std::ofstream out(temp, std::ios::binary | std::ios::trunc);
          auto reader = stub->GetArtifact(&ctx, request);
          v1::GetArtifactResponse piece;
          while (reader->Read(&piece)) {
            if (piece.has_artifact()) continue;
            out.write(piece.chunk().data(), static_cast<std::streamsize>(piece.chunk().size()));
          }
          return reader->Finish();
        },
        call_options(ep, milliseconds(ep.timeout_seconds * 1000 + (a.size() >> 10))));
    if (!st.ok()) return rpc_error(cmd, st);
    auto digest = service::sha256_of_file(temp);
    if (!digest.ok() || digest->value() != a.sha256() ||
        static_cast<int64_t>(fs::file_size(temp, ec)) != a.size()) {
      fs::remove(temp, ec);
      return print_error(cmd, "artifact " + a.name() + " arrived corrupted (size or SHA-256)",
                         kExitFailed);
    }
    fs::rename(temp, dest, ec);
    if (ec) return print_error(cmd, "cannot write " + dest.string(), kExitFailed);
    std::printf("%s  %lld bytes\n", dest.string().c_str(), static_cast<long long>(a.size()));
  }
  return kExitOk;
}

}  // namespace scanrig::cli
