// The deployment files (deploy/k8s/, deploy/systemd/, deploy/cluster.sh) against the code they
// drive: every flag they pass is one the executable's --help lists, every config they carry
// passes the front end's own parser (scanrig-server --check-config, which refuses unknown
// keys), ports, probes and grace periods agree with the config, the KEDA scaler's query runs
// on the real schema and counts what it claims, and the cluster launcher really starts a
// two-front-end cluster that serves a job and stops cleanly.
//
// The manifests are parsed by kubectl (Debian's kubernetes-client), offline: `kubectl apply
// --dry-run=client` needs an API server even in client mode (it asks the server which kinds
// exist, and for the OpenAPI schema to validate against), so the test uses `kubectl annotate
// --local -f FILE -o json`, which decodes every document without a server. That checks the
// YAML, apiVersion, kind and metadata of each object, not the fields of its spec against
// Kubernetes' schema; the fields this project relies on are checked here by name.
#include <gtest/gtest.h>
#include <httplib.h>
#include <libpq-fe.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <thread>

#include "core/file_io.h"
#include "integration/service_cluster.h"
#include "proto/contract/sha256.h"
#include "server/front_end.h"
#include "server/pg_job_store.h"
#include "support/throwaway_postgres.h"

namespace scanrig::testing {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const fs::path kDeploy = fs::path(SCANRIG_SOURCE_DIR) / "deploy";

// Runs a command line; its stdout (stderr to `err_file`) and exit code.
std::string capture(const std::string& command, int* code, const std::string& err_file) {
  std::string out;
  FILE* pipe = popen((command + " 2>'" + err_file + "'").c_str(), "r");
  if (pipe == nullptr) {
    *code = -1;
    return out;
  }
  char buf[4096];
  for (size_t n; (n = fread(buf, 1, sizeof buf, pipe)) > 0;) out.append(buf, n);
  const int status = pclose(pipe);
  *code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return out;
}

class DeployFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("scanrig-deploy-" + service::random_hex(6));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string err_file() const { return (dir_ / "stderr").string(); }

  // Every object of deploy/k8s/*.yaml, decoded by kubectl without a server; empty with a
  // skip reason when kubectl is not installed.
  std::vector<json> manifests(std::string* skip) {
    int code = 0;
    capture("command -v kubectl", &code, err_file());
    if (code != 0) {
      *skip = "kubectl is not installed (deploy/install-deps.sh installs kubernetes-client)";
      return {};
    }
    std::vector<json> objects;
    for (const auto& entry : fs::directory_iterator(kDeploy / "k8s")) {
      if (entry.path().extension() != ".yaml") continue;
      const std::string text = capture(
          "KUBECONFIG=/dev/null kubectl annotate --local -o json scanrig.dev/checked=1 -f '" +
              entry.path().string() + "'",
          &code, err_file());
      EXPECT_EQ(code, 0) << "kubectl cannot decode " << entry.path() << ": " << slurp(err_file());
      // One JSON document per object, one after the other.
      std::istringstream in(text);
      while (in >> std::ws && in.peek() != EOF) {
        json object;
        in >> object;
        object["file"] = entry.path().filename().string();
        objects.push_back(std::move(object));
      }
    }
    return objects;
  }

  static const json& find(const std::vector<json>& objects, const std::string& kind,
                          const std::string& name) {
    static const json none;
    for (const json& o : objects) {
      if (o.value("kind", "") == kind && o["metadata"].value("name", "") == name) return o;
    }
    ADD_FAILURE() << "no " << kind << " named " << name << " in deploy/k8s";
    return none;
  }

  // The --help text of a built executable.
  std::string help_of(const std::string& exe) {
    int code = 0;
    const std::string text = capture("'" + exe + "' --help", &code, err_file());
    EXPECT_EQ(code, 0) << exe << " --help failed";
    return text;
  }

  // Every --flag in `args` is listed by the executable's --help.
  void expect_flags_exist(const std::vector<std::string>& args, const std::string& exe,
                          const std::string& where) {
    const std::string help = help_of(exe);
    int flags = 0;
    for (const std::string& a : args) {
      if (a.rfind("--", 0) != 0) continue;
      const std::string flag = a.substr(0, a.find('='));
      const std::regex listed("(^|[\\s,])" + flag + "([\\s,=]|$)");
      EXPECT_TRUE(std::regex_search(help, listed))
          << where << " passes " << flag << ", which " << fs::path(exe).filename().string()
          << " --help does not list";
      ++flags;
    }
    EXPECT_GT(flags, 0) << where << ": no flag found to check";
  }

  // scanrig-server --check-config on `config` (with `tokens` as its tokens_file).
  void expect_config_valid(json config, const std::string& tokens, const std::string& where) {
    const fs::path tokens_path = dir_ / (where + ".tokens.json");
    ASSERT_TRUE(write_file(tokens_path.string(), tokens).ok());
    ASSERT_TRUE(config.contains("tokens_file")) << where << " keeps its tokens apart";
    config["tokens_file"] = tokens_path.string();
    const fs::path path = dir_ / (where + ".config.json");
    ASSERT_TRUE(write_file(path.string(), config.dump()).ok());
    int code = 0;
    const std::string out = capture(
        std::string("'") + SCANRIG_SERVER_EXE + "' --check-config --config '" + path.string() + "'",
        &code, err_file());
    EXPECT_EQ(code, 0) << where << " is refused by the config parser: " << slurp(err_file());
    EXPECT_NE(out.find("valid"), std::string::npos) << out;
  }

  fs::path dir_;
};

int port_of(const std::string& address) {
  return std::stoi(address.substr(address.rfind(':') + 1));
}

const json& container(const json& deployment) {
  return deployment["spec"]["template"]["spec"]["containers"][0];
}

int container_port(const json& c, const std::string& name) {
  for (const json& p : c["ports"]) {
    if (p.value("name", "") == name) return p["containerPort"].get<int>();
  }
  ADD_FAILURE() << "container " << c.value("name", "") << " has no port named " << name;
  return -1;
}

TEST_F(DeployFiles, ManifestsDecodeWithKubectlAndHoldEveryObjectTheDeploymentNeeds) {
  std::string skip;
  const std::vector<json> objects = manifests(&skip);
  if (!skip.empty()) GTEST_SKIP() << skip;
  std::map<std::string, int> kinds;
  for (const json& o : objects) {
    ++kinds[o["kind"].get<std::string>()];
    if (o["kind"] != "Namespace") {
      EXPECT_EQ(o["metadata"].value("namespace", ""), "scanrig")
          << o["kind"] << " " << o["metadata"]["name"] << " in " << o["file"];
    }
  }
  EXPECT_EQ(kinds["Deployment"], 2) << "front end and worker";
  EXPECT_EQ(kinds["ConfigMap"], 1);
  EXPECT_EQ(kinds["Secret"], 1);
  EXPECT_EQ(kinds["PodDisruptionBudget"], 2);
  EXPECT_EQ(kinds["ScaledObject"], 1);
  EXPECT_EQ(kinds["TriggerAuthentication"], 1);
  EXPECT_EQ(kinds["Service"], 2) << "clients' and workers' headless services";
}

TEST_F(DeployFiles, ManifestFlagsConfigPortsProbesAndGraceAgreeWithTheCode) {
  std::string skip;
  const std::vector<json> objects = manifests(&skip);
  if (!skip.empty()) GTEST_SKIP() << skip;
  const json& config_map = find(objects, "ConfigMap", "scanrig-config");
  const json& secret = find(objects, "Secret", "scanrig-secrets");
  const json& fe = find(objects, "Deployment", "scanrig-frontend");
  const json& worker = find(objects, "Deployment", "scanrig-worker");
  ASSERT_FALSE(config_map.is_null() || secret.is_null() || fe.is_null() || worker.is_null());

  const json config = json::parse(config_map["data"]["config.json"].get<std::string>());
  const json secrets = secret["stringData"];
  expect_config_valid(config, secrets["tokens.json"].get<std::string>(), "k8s");
  bool worker_token_listed = false;
  for (const json& t : json::parse(secrets["tokens.json"].get<std::string>())) {
    worker_token_listed |= t["role"] == "worker" && t["token"] == secrets["worker-token"];
  }
  EXPECT_TRUE(worker_token_listed) << "the workers' token is a worker token of tokens.json";

  // The front end: its flags, ports, probes and grace period.
  const json& fc = container(fe);
  std::vector<std::string> fe_args = fc["args"].get<std::vector<std::string>>();
  expect_flags_exist(fe_args, SCANRIG_SERVER_EXE, "the front-end Deployment");
  EXPECT_EQ(fc["command"][0], "/usr/local/bin/scanrig-server");
  const int clients = container_port(fc, "clients");
  EXPECT_EQ(clients, port_of(config["listen"]));
  EXPECT_EQ(container_port(fc, "workers"), port_of(config["worker_listen"]));
  EXPECT_EQ(container_port(fc, "metrics"), port_of(config["metrics_listen"]));
  EXPECT_EQ(fe["spec"]["template"]["metadata"]["annotations"]["prometheus.io/port"],
            std::to_string(port_of(config["metrics_listen"])));
  EXPECT_EQ(fc["readinessProbe"]["grpc"]["port"], clients) << "grpc.health.v1 on the client port";
  EXPECT_FALSE(fc["readinessProbe"]["grpc"].contains("service"))
      << "readiness asks for service \"\", which follows the job store";
  for (const char* probe : {"livenessProbe", "startupProbe"}) {
    EXPECT_EQ(fc[probe]["grpc"]["port"], clients) << probe;
    EXPECT_EQ(fc[probe]["grpc"]["service"], service::kLivenessService)
        << probe << " asks for the service that does not follow the database";
  }
  const int64_t drain_ms = config["drain_grace_ms"].get<int64_t>();
  EXPECT_GT(fe["spec"]["template"]["spec"]["terminationGracePeriodSeconds"].get<int64_t>() * 1000,
            drain_ms + 5000)
      << "Kubernetes waits past the drain (drain_grace_ms) before SIGKILL";
  // The ConfigMap and the Secret are mounted where --config and tokens_file look.
  ASSERT_EQ(fe_args.at(0), "--config");
  std::map<std::string, std::string> mounted;  // volume name -> mount path
  for (const json& m : fc["volumeMounts"]) mounted[m["name"]] = m["mountPath"];
  for (const json& v : fe["spec"]["template"]["spec"]["volumes"]) {
    const std::string at = mounted[v["name"]];
    if (v.contains("configMap")) {
      EXPECT_EQ(v["configMap"]["name"], "scanrig-config");
      EXPECT_EQ(at + "/config.json", fe_args[1]) << "--config names the ConfigMap's file";
    }
    if (v.contains("secret")) {
      EXPECT_EQ(v["secret"]["secretName"], "scanrig-secrets");
      EXPECT_EQ(at + "/tokens.json", config["tokens_file"]) << "tokens_file names the Secret's";
    }
  }

  // The worker: flags, its front-end target names the workers' service and port.
  const json& wc = container(worker);
  const std::vector<std::string> w_args = wc["args"].get<std::vector<std::string>>();
  expect_flags_exist(w_args, SCANRIG_WORKER_EXE, "the worker Deployment");
  std::map<std::string, std::string> flag;
  for (size_t i = 0; i + 1 < w_args.size(); ++i) flag[w_args[i]] = w_args[i + 1];
  const json& workers_service = find(objects, "Service", "scanrig-frontend-workers");
  EXPECT_EQ(workers_service["spec"]["clusterIP"], "None")
      << "headless: the worker's round-robin channel sees every front end";
  EXPECT_EQ(flag["--server"], "dns:///scanrig-frontend-workers.scanrig.svc.cluster.local:" +
                                  std::to_string(port_of(config["worker_listen"])));
  EXPECT_EQ(container_port(wc, "metrics"), port_of(flag["--metrics-listen"]));
  EXPECT_EQ(wc["env"][0]["valueFrom"]["secretKeyRef"]["key"], "worker-token");
  EXPECT_GE(worker["spec"]["template"]["spec"]["terminationGracePeriodSeconds"].get<int>(), 30)
      << "time to stop the runner and give the attempt back";

  // KEDA scales the worker Deployment with the Secret's password; PDBs select real pods.
  const json& scaled = find(objects, "ScaledObject", "scanrig-worker");
  EXPECT_EQ(scaled["spec"]["scaleTargetRef"]["name"], "scanrig-worker");
  const json& trigger = scaled["spec"]["triggers"][0];
  EXPECT_EQ(trigger["type"], "postgresql");
  const json& auth = find(objects, "TriggerAuthentication",
                          trigger["authenticationRef"]["name"].get<std::string>());
  EXPECT_EQ(auth["spec"]["secretTargetRef"][0]["key"], "pg-password");
  EXPECT_TRUE(secrets.contains("pg-password"));
  const std::string database = config["database"];
  EXPECT_NE(database.find("host=" + trigger["metadata"]["host"].get<std::string>()),
            std::string::npos)
      << "the scaler reads the database the front ends use";
  EXPECT_NE(database.find("dbname=" + trigger["metadata"]["dbName"].get<std::string>()),
            std::string::npos);
  for (const char* name : {"scanrig-frontend", "scanrig-worker"}) {
    const json& pdb = find(objects, "PodDisruptionBudget", name);
    EXPECT_EQ(pdb["spec"]["selector"]["matchLabels"],
              find(objects, "Deployment", name)["spec"]["selector"]["matchLabels"])
        << name << "'s budget covers its pods";
  }
}

TEST_F(DeployFiles, TheScalerQueryCountsQueuedAndRunningJobsOnTheRealSchema) {
  std::string skip;
  const std::vector<json> objects = manifests(&skip);
  if (!skip.empty()) GTEST_SKIP() << skip;
  auto& pg = ThrowawayPostgres::shared();
  if (!pg.ok()) GTEST_SKIP() << pg.why();
  const std::string query =
      find(objects, "ScaledObject", "scanrig-worker")["spec"]["triggers"][0]["metadata"]["query"];
  const std::string db = pg.create_database();
  service::PgJobStore store;
  ASSERT_TRUE(store.open(pg.conninfo(db)).ok()) << "the schema, migrated";
  // 3 queued (one in a retry backoff: still work for a worker soon), 2 running, 4 finished.
  const std::vector<service::JobState> states = {
      service::JobState::kQueued,  service::JobState::kQueued,    service::JobState::kQueued,
      service::JobState::kRunning, service::JobState::kRunning,   service::JobState::kSucceeded,
      service::JobState::kFailed,  service::JobState::kCancelled, service::JobState::kSucceeded};
  for (size_t i = 0; i < states.size(); ++i) {
    service::JobRecord j;
    j.id = service::JobId::generate();
    j.tenant = service::TenantId("t");
    j.template_name = "mannequin";
    j.scan_digest = service::BlobDigest(std::string(64, 'a'));
    j.state = states[i];
    j.not_before_ms = i == 0 ? int64_t{1} << 50 : 0;
    ASSERT_TRUE(store.insert_job(j).ok());
  }
  PGconn* c = PQconnectdb(pg.conninfo(db).c_str());
  ASSERT_EQ(PQstatus(c), CONNECTION_OK);
  PGresult* r = PQexec(c, query.c_str());
  ASSERT_EQ(PQresultStatus(r), PGRES_TUPLES_OK) << PQresultErrorMessage(r);
  ASSERT_EQ(PQntuples(r), 1) << "KEDA reads one row";
  ASSERT_EQ(PQnfields(r), 1) << "... of one integer";
  EXPECT_EQ(std::string(PQgetvalue(r, 0, 0)), "5") << "queued + running";
  PQclear(r);
  PQfinish(c);
}

TEST_F(DeployFiles, SystemdUnitsPassSystemdAnalyzeAndUseOnlyRealFlagsAndConfigKeys) {
  const std::string units[] = {"scanrig-server.service", "scanrig-worker@.service"};
  for (const std::string& unit : units) {
    const std::string text = slurp((kDeploy / "systemd" / unit).string());
    std::smatch exec;
    ASSERT_TRUE(std::regex_search(text, exec, std::regex("\nExecStart=([^\n]+)"))) << unit;
    std::istringstream words(exec[1].str());
    std::vector<std::string> args;
    for (std::string w; words >> w;) args.push_back(w);
    const bool server = args[0] == "/usr/local/bin/scanrig-server";
    EXPECT_TRUE(server || args[0] == "/usr/local/bin/scanrig-worker") << args[0];
    expect_flags_exist(args, server ? SCANRIG_SERVER_EXE : SCANRIG_WORKER_EXE, unit);
  }
  const json example = json::parse(slurp((kDeploy / "systemd" / "scanrig-server.json").string()));
  expect_config_valid(example,
                      R"([{"token": "a-client-token-0001", "tenant": "booth", "role": "client"}])",
                      "systemd");

  int code = 0;
  capture("command -v systemd-analyze", &code, err_file());
  if (code != 0) GTEST_SKIP() << "systemd-analyze is not installed; flags and config checked";
  // systemd-analyze verify checks every directive and that ExecStart's program exists: the
  // units are checked as installed, with the built executables at /usr/local/bin's place.
  const fs::path root = dir_ / "units";
  fs::create_directories(root);
  for (const std::string& unit : units) {
    std::string text = slurp((kDeploy / "systemd" / unit).string());
    text =
        std::regex_replace(text, std::regex("/usr/local/bin/scanrig-server"), SCANRIG_SERVER_EXE);
    text =
        std::regex_replace(text, std::regex("/usr/local/bin/scanrig-worker"), SCANRIG_WORKER_EXE);
    const std::string name = unit == "scanrig-worker@.service" ? "scanrig-worker@1.service" : unit;
    ASSERT_TRUE(write_file((root / unit).string(), text).ok());
    const std::string out =
        capture("cd '" + root.string() +
                    "' && SYSTEMD_LOG_LEVEL=warning systemd-analyze verify "
                    "--man=no '" +
                    unit + "' " + (name != unit ? "'" + name + "'" : std::string()),
                &code, err_file());
    const std::string err = slurp(err_file());
    // A container without systemd as PID 1 prints notes about the running manager; only
    // messages about our unit files count.
    std::istringstream lines(out + err);
    for (std::string line; std::getline(lines, line);) {
      EXPECT_EQ(line.find(unit.substr(0, unit.find('@'))), std::string::npos)
          << "systemd-analyze verify on " << unit << ": " << line;
    }
  }
}

// GET http://address/metrics; "" if it cannot be reached.
std::string scrape(const std::string& host, int port) {
  httplib::Client http(host, port);
  http.set_connection_timeout(5);
  http.set_read_timeout(5);
  auto response = http.Get("/metrics");
  return response ? response->body : "";
}

TEST_F(DeployFiles, ClusterScriptRunsTwoFrontEndsOnOneDatabaseAndStopsCleanly) {
  if (!ThrowawayPostgres::shared().ok()) GTEST_SKIP() << ThrowawayPostgres::shared().why();
  const Subject& subject = small_subject();
  const fs::path dir = dir_ / "cluster";
  // Ports from the free range of this run; the script adds 1 and 2 to the first.
  const int port = 20000 + static_cast<int>(getpid() % 20000) * 2;
  const int worker_metrics = free_port();
  const pid_t script = spawn(
      {"/bin/bash", (kDeploy / "cluster.sh").string(), dir.string(), "2"},
      {"SCANRIG_BUILD_DIR=" + fs::path(SCANRIG_SERVER_EXE).parent_path().parent_path().string(),
       "SCANRIG_CLUSTER_PORT=" + std::to_string(port),
       "SCANRIG_CLUSTER_WORKER_METRICS_PORT=" + std::to_string(worker_metrics),
       "SCANRIG_WORKER_ARGS=--pipeline-until decode --lease-wait-ms 2000"},
      (dir_ / "cluster.out").string(), (dir_ / "cluster.err").string());
  for (int i = 0; i < 600 && !fs::exists(dir / "server.addr"); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(fs::exists(dir / "server.addr"))
      << "the cluster did not start: " << slurp((dir_ / "cluster.err").string());
  const std::string target = slurp((dir / "server.addr").string());
  EXPECT_EQ(target,
            "ipv4:127.0.0.2:" + std::to_string(port) + ",127.0.0.3:" + std::to_string(port) + "\n");
  const std::string token = slurp((dir / "client.token").string());

  // Two jobs, each submitted to one front end alone, both run by the workers of both.
  std::vector<std::string> ids;
  for (const char* host : {"127.0.0.2", "127.0.0.3"}) {
    const std::string out = (dir_ / (std::string("submit-") + host)).string();
    const pid_t cli =
        spawn({SCANRIG_CLI_EXE, "submit", subject.scan, "--landmarks", subject.landmarks, "--wait",
               "--server", std::string(host) + ":" + std::to_string(port)},
              {"SCANRIG_TOKEN=" + token}, out, out + ".err");
    EXPECT_EQ(wait_for(cli, 120'000), 0)
        << "submit through " << host << ": " << slurp(out) << slurp(out + ".err");
  }
  for (const char* host : {"127.0.0.2", "127.0.0.3"}) {
    const std::string text = scrape(host, port + 2);
    EXPECT_NE(text.find("scanrig_jobs{state=\"SUCCEEDED\"} 2\n"), std::string::npos)
        << host << " sees both jobs in the shared database:\n"
        << text;
  }
  const std::string w0 = scrape("127.0.0.1", worker_metrics);
  const std::string w1 = scrape("127.0.0.1", worker_metrics + 1);
  EXPECT_NE(w0.find("scanrig_worker_busy"), std::string::npos) << "worker 0's metrics";
  EXPECT_NE(w1.find("scanrig_worker_busy"), std::string::npos) << "worker 1's metrics";

  const std::string banner = slurp((dir_ / "cluster.out").string());
  std::smatch pg_dir;
  ASSERT_TRUE(std::regex_search(banner, pg_dir, std::regex("PostgreSQL in (\\S+),"))) << banner;
  kill(script, SIGTERM);
  EXPECT_EQ(wait_for(script, 60'000), 0)
      << "a clean stop: " << slurp((dir_ / "cluster.err").string());
  EXPECT_FALSE(fs::exists(pg_dir[1].str())) << "the throwaway database is removed";
  EXPECT_EQ(scrape("127.0.0.2", port + 2), "") << "front end 1 stopped";
  EXPECT_EQ(scrape("127.0.0.3", port + 2), "") << "front end 2 stopped";
  EXPECT_EQ(scrape("127.0.0.1", worker_metrics), "") << "worker 0 stopped";
  for (int n = 1; n <= 2; ++n) {
    const std::string log = slurp((dir / ("fe" + std::to_string(n) + ".log")).string());
    EXPECT_NE(log.find("front end stopped"), std::string::npos)
        << "front end " << n << " drained on SIGTERM:\n"
        << log;
  }
}

}  // namespace
}  // namespace scanrig::testing
