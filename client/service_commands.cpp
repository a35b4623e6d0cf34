// scanrig submit / status / watch / list / cancel / erase-tenant / fetch: the service
// commands. Parsing only; the calls are in client/service_client.cpp.
#include <CLI/CLI.hpp>
#include <cstdlib>
#include <memory>

#include "client/command.h"
#include "client/service_client.h"

namespace scanrig::cli {
namespace {

// Options every service command takes. The token comes from --token or $SCANRIG_TOKEN, the
// server from --server or $SCANRIG_SERVER.
void add_endpoint_options(CLI::App* cmd, ServiceEndpoint& ep) {
  if (const char* s = std::getenv("SCANRIG_SERVER"); s && *s) ep.server = s;
  if (const char* t = std::getenv("SCANRIG_TOKEN"); t && *t) ep.token = t;
  cmd->add_option("--server", ep.server, "front end host:port (default $SCANRIG_SERVER)")
      ->capture_default_str();
  cmd->add_option("--token", ep.token, "bearer token (default $SCANRIG_TOKEN)");
  cmd->add_option("--tls-ca", ep.tls_ca_file, "PEM root certificate: connect with TLS");
  cmd->add_option("--timeout", ep.timeout_seconds, "deadline of each call, s")
      ->capture_default_str()
      ->check(CLI::Range(1, 3600));
}

}  // namespace

void add_service_commands(CLI::App& app, CommandResult& result) {
  auto ep = std::make_shared<ServiceEndpoint>();
  auto submit = std::make_shared<SubmitArgs>();
  auto wait = std::make_shared<bool>(false);
  auto job = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto state = std::make_shared<std::string>();
  auto limit = std::make_shared<int>(100);

  CLI::App* s =
      app.add_subcommand("submit", "upload a Draco scan and landmarks; prints the job id");
  s->add_option("scan", submit->scan_path,
                "the scan: .drc as is, or .ply / .obj (Draco-encoded before upload)")
      ->required()
      ->check(CLI::ExistingFile);
  s->add_option("--landmarks", submit->landmarks_path, "landmark JSON")
      ->required()
      ->check(CLI::ExistingFile);
  s->add_option("--template", submit->template_name, "template to fit")->capture_default_str();
  s->add_option("--settings", submit->settings_path, "settings overrides (JSON)")
      ->check(CLI::ExistingFile);
  s->add_option("--idempotency-key", submit->idempotency_key,
                "makes a repeated submit return the same job (default: a random key)");
  s->add_flag("--wait", *wait, "follow the job until it ends; exit code from its final state");
  add_endpoint_options(s, *ep);
  s->callback([=, &result] { result.exit_code = submit_job(*ep, *submit, *wait); });

  CLI::App* st =
      app.add_subcommand("status", "state, progress, error, artifacts and levels of a job");
  st->add_option("job", *job, "job id")->required();
  add_endpoint_options(st, *ep);
  st->callback([=, &result] { result.exit_code = job_status(*ep, *job); });

  CLI::App* w = app.add_subcommand("watch", "follow a job until it ends (progress bar on a tty)");
  w->add_option("job", *job, "job id")->required();
  add_endpoint_options(w, *ep);
  w->callback([=, &result] { result.exit_code = watch_job(*ep, *job); });

  CLI::App* l = app.add_subcommand("list", "your jobs, newest first");
  l->add_option("--state", *state, "queued, running, succeeded, failed or cancelled");
  l->add_option("--limit", *limit, "at most this many")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  add_endpoint_options(l, *ep);
  l->callback([=, &result] { result.exit_code = list_jobs(*ep, *state, *limit); });

  CLI::App* c = app.add_subcommand("cancel", "cancel a queued or running job");
  c->add_option("job", *job, "job id")->required();
  add_endpoint_options(c, *ep);
  c->callback([=, &result] { result.exit_code = cancel_job(*ep, *job); });

  auto tenant = std::make_shared<std::string>();
  CLI::App* e = app.add_subcommand(
      "erase-tenant",
      "operators: delete the scans and artifacts of every finished job of a tenant now");
  e->add_option("tenant", *tenant, "the tenant, as the server's tokens name it")->required();
  add_endpoint_options(e, *ep);
  e->callback([=, &result] { result.exit_code = erase_tenant(*ep, *tenant); });

  CLI::App* f = app.add_subcommand("fetch", "download a finished job's artifacts (verified)");
  f->add_option("job", *job, "job id")->required();
  f->add_option("--out", *out, "output folder")->required();
  add_endpoint_options(f, *ep);
  f->callback([=, &result] { result.exit_code = fetch_job(*ep, *job, *out); });
}

}  // namespace scanrig::cli
