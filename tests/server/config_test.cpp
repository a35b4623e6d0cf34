// load_config: every key it knows is read, a key it does not know is refused with its name,
// and tokens may come from a file of their own (a Kubernetes Secret beside a ConfigMap).
#include <gtest/gtest.h>

#include <filesystem>

#include "core/file_io.h"
#include "proto/contract/sha256.h"
#include "server/config.h"

namespace scanrig::service {
namespace {

namespace fs = std::filesystem;

class ConfigTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("scanrig-config-" + random_hex(6));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  StatusOr<ServerConfig> load(const std::string& text) {
    const std::string path = (dir_ / "config.json").string();
    EXPECT_TRUE(write_file(path, text).ok());
    return load_config(path);
  }
  fs::path dir_;
};

constexpr const char* kToken =
    R"({"token": "client-token-0000001", "tenant": "booth", "role": "client"})";

TEST_F(ConfigTest, ReadsMetricsListenAndTokensFromAFileBesideTheInlineOnes) {
  ASSERT_TRUE(write_file((dir_ / "tokens.json").string(),
                         R"([{"token": "worker-token-000001", "tenant": "w", "role": "worker"}])")
                  .ok());
  auto c = load(std::string(R"({"data_dir": "data", "metrics_listen": "127.0.0.1:9464",
      "tokens_file": "tokens.json", "tokens": [)") +
                kToken + "]}");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->metrics_listen, "127.0.0.1:9464");
  ASSERT_EQ(c->tokens.size(), 2u) << "the inline token and the file's";
  EXPECT_EQ(c->tokens[1].role, Role::kWorker) << "the file's token, with its role";
  EXPECT_EQ(c->data_dir, (dir_ / "data").string()) << "relative to the config's folder";
}

TEST_F(ConfigTest, ReadsTheWebPageFoldersRelativeToTheConfig) {
  auto c = load(std::string(R"({"data_dir": "data", "http": {"listen": "127.0.0.1:0",
      "web_dir": "web", "three_dir": "/opt/three"}, "tokens": [)") +
                kToken + "]}");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->http_web_dir, (dir_ / "web").string());
  EXPECT_EQ(c->http_three_dir, "/opt/three");
}

TEST_F(ConfigTest, UnknownKeysAreRefusedAtEveryLevel) {
  const std::string tokens = std::string(R"("tokens": [)") + kToken + "]";
  struct Case {
    std::string json, names;
  };
  for (const Case& k : std::vector<Case>{
           {R"({"data_dir": "d", "metrics_listne": "x", )" + tokens + "}", "'metrics_listne'"},
           {R"({"data_dir": "d", "queue": {"lease_ttl": 5}, )" + tokens + "}", "queue: unknown"},
           {R"({"data_dir": "d", "limits": {"max_scan_byte": 5}, )" + tokens + "}", "limits:"},
           {R"({"data_dir": "d", "tls": {"cert": "x"}, )" + tokens + "}", "tls: unknown"},
           {R"({"data_dir": "d", "retention": {"tenants": {"a": {"file_ms": 1}}}, )" + tokens + "}",
            "retention.tenants.a"},
           {R"({"data_dir": "d", "tokens": [{"token": "client-token-0000001", "tenant": "t",
              "rol": "client"}]})",
            "tokens[]: unknown key 'rol'"}}) {
    auto c = load(k.json);
    ASSERT_FALSE(c.ok()) << "accepted: " << k.json;
    EXPECT_EQ(c.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(c.status().message().find(k.names), std::string::npos) << c.status();
  }
}

// The workers `scanrig-server --workers` starts are told how to reach a TLS front end, and a
// front end that could not give them what they need says which setting is missing.
TEST_F(ConfigTest, EmbeddedWorkersGetTheTlsOptionsTheFrontEndNeeds) {
  const std::string tokens = std::string(R"("tokens": [)") + kToken + "]";
  auto plain = load(R"({"data_dir": "d", )" + tokens + "}");
  ASSERT_TRUE(plain.ok()) << plain.status();
  auto none = embedded_worker_tls_args(*plain);
  ASSERT_TRUE(none.ok()) << none.status();
  EXPECT_TRUE(none->empty()) << "no TLS options for a plaintext front end";

  auto mtls = load(R"({"data_dir": "d", "tls": {"cert_file": "s.pem", "key_file": "s.key",
      "client_ca_file": "ca.pem", "embedded_workers": {"ca_file": "ca.pem",
      "cert_file": "w.pem", "key_file": "w.key"}}, )" +
                   tokens + "}");
  ASSERT_TRUE(mtls.ok()) << mtls.status();
  auto args = embedded_worker_tls_args(*mtls);
  ASSERT_TRUE(args.ok()) << args.status();
  const std::vector<std::string> expected = {"--tls-ca",   (dir_ / "ca.pem").string(),
                                             "--tls-cert", (dir_ / "w.pem").string(),
                                             "--tls-key",  (dir_ / "w.key").string()};
  EXPECT_EQ(*args, expected) << "paths relative to the config's folder";

  auto no_ca = load(R"({"data_dir": "d", "tls": {"cert_file": "s.pem", "key_file": "s.key"}, )" +
                    tokens + "}");
  ASSERT_TRUE(no_ca.ok()) << no_ca.status();
  auto refused = embedded_worker_tls_args(*no_ca);
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kFailedPrecondition) << refused.status();
  EXPECT_NE(refused.status().message().find("tls.embedded_workers.ca_file"), std::string::npos)
      << refused.status();

  auto no_cert = load(R"({"data_dir": "d", "tls": {"cert_file": "s.pem", "key_file": "s.key",
      "client_ca_file": "ca.pem", "embedded_workers": {"ca_file": "ca.pem"}}, )" +
                      tokens + "}");
  ASSERT_TRUE(no_cert.ok()) << no_cert.status();
  auto no_client_cert = embedded_worker_tls_args(*no_cert);
  EXPECT_EQ(no_client_cert.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(no_client_cert.status().message().find("embedded_workers.cert_file"), std::string::npos)
      << no_client_cert.status();

  auto half = load(R"({"data_dir": "d", "tls": {"cert_file": "s.pem", "key_file": "s.key",
      "embedded_workers": {"ca_file": "ca.pem", "cert_file": "w.pem"}}, )" +
                   tokens + "}");
  EXPECT_EQ(half.status().code(), absl::StatusCode::kInvalidArgument) << "cert without key";
}

TEST_F(ConfigTest, AMissingOrMalformedTokensFileIsAnError) {
  auto missing = load(R"({"data_dir": "d", "tokens_file": "absent.json"})");
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound) << missing.status();
  ASSERT_TRUE(write_file((dir_ / "bad.json").string(), "{not json").ok());
  auto bad = load(R"({"data_dir": "d", "tokens_file": "bad.json"})");
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument) << bad.status();
}

TEST_F(ConfigTest, TheGeneratedLocalConfigLoads) {
  const std::string path = (dir_ / "local.json").string();
  ASSERT_TRUE(write_local_config(path, (dir_ / "data").string(), "127.0.0.1:0").ok());
  auto c = load_config(path);
  EXPECT_TRUE(c.ok()) << c.status();
}

}  // namespace
}  // namespace scanrig::service
