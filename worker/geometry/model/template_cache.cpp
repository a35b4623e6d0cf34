#include "model/template_cache.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>

#include "absl/strings/str_cat.h"
#include "core/file_io.h"
#include "core/stopwatch.h"

namespace scanrig {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr int kManifestVersion = 2;
constexpr char kExactFile[] = "exact.bin";

// The glb stores positions, normals, UVs, weights and the joint centres (inverse bind matrices)
// as floats; exact.bin keeps their doubles, so a template from the cache is bit for bit the one
// that was built (a fit that runs to its iteration cap is sensitive to the last float bit).
std::string exact_bytes(const Template& t) {
  std::string out;
  auto put = [&](double v) { out.append(reinterpret_cast<const char*>(&v), sizeof v); };
  auto put_count = [&](size_t n) { put(static_cast<double>(n)); };
  put_count(t.mesh.positions.size());
  for (const Vec3& p : t.mesh.positions) put(p.x), put(p.y), put(p.z);
  put_count(t.mesh.normals.size());
  for (const Vec3& n : t.mesh.normals) put(n.x), put(n.y), put(n.z);
  put_count(t.mesh.uvs.size());
  for (const Vec2& uv : t.mesh.uvs) put(uv.x), put(uv.y);
  put_count(t.mesh.skin.size());
  for (const SkinInfluences& s : t.mesh.skin) {
    for (int k = 0; k < SkinInfluences::kMaxInfluences; ++k) put(s.bone[k]), put(s.weight[k]);
  }
  for (const JointSpec& j : t.skeleton.joints) {
    put(j.rest_position.x), put(j.rest_position.y), put(j.rest_position.z);
  }
  return out;
}

// Puts exact.bin's doubles back into a template read from the glb; false if they do not fit.
bool apply_exact_bytes(const std::string& bytes, Template* t) {
  size_t at = 0;
  auto get = [&](double* v) {
    if (at + sizeof(double) > bytes.size()) return false;
    std::memcpy(v, bytes.data() + at, sizeof(double));
    at += sizeof(double);
    return true;
  };
  auto count_is = [&](size_t n) {
    double c = 0;
    return get(&c) && c == static_cast<double>(n);
  };
  bool ok = count_is(t->mesh.positions.size());
  for (Vec3& p : t->mesh.positions) ok = ok && get(&p.x) && get(&p.y) && get(&p.z);
  ok = ok && count_is(t->mesh.normals.size());
  for (Vec3& n : t->mesh.normals) ok = ok && get(&n.x) && get(&n.y) && get(&n.z);
  ok = ok && count_is(t->mesh.uvs.size());
  for (Vec2& uv : t->mesh.uvs) ok = ok && get(&uv.x) && get(&uv.y);
  ok = ok && count_is(t->mesh.skin.size());
  for (SkinInfluences& s : t->mesh.skin) {
    for (int k = 0; k < SkinInfluences::kMaxInfluences; ++k) {
      double bone = 0;
      ok = ok && get(&bone) && get(&s.weight[k]) && bone == s.bone[k];
    }
  }
  for (JointSpec& j : t->skeleton.joints) {
    ok = ok && get(&j.rest_position.x) && get(&j.rest_position.y) && get(&j.rest_position.z);
  }
  return ok && at == bytes.size();
}

std::string hex16(uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

StatusOr<uint64_t> file_hash(const fs::path& path) {
  SCANRIG_ASSIGN_OR_RETURN(const std::string bytes, read_file(path.string()));
  return fnv1a64(bytes);
}

// The in-process cache: one entry per (name, key); jobs of one worker process share it.
struct MemoryCache {
  std::mutex mutex;
  std::map<std::string, std::shared_ptr<const Template>> entries;
};
MemoryCache& memory_cache() {
  static MemoryCache cache;
  return cache;
}

// Reads an entry and checks it against its manifest; any mismatch is an error (rebuild).
StatusOr<Template> read_entry(const fs::path& dir, const std::string& name,
                              const std::string& key) {
  SCANRIG_ASSIGN_OR_RETURN(const std::string text, read_file((dir / "manifest.json").string()));
  const json m = json::parse(text, nullptr, false);
  if (m.is_discarded() || !m.is_object() || m.value("version", 0) != kManifestVersion ||
      m.value("key", "") != key || m.value("name", "") != name || !m.contains("files") ||
      !m["files"].is_object()) {
    return absl::DataLossError("manifest.json is not this entry's");
  }
  for (const std::string& file :
       {name + ".glb", name + ".template.json", std::string(kExactFile)}) {
    const json& f = m["files"];
    if (!f.contains(file) || !f[file].is_string()) {
      return absl::DataLossError(absl::StrCat("manifest.json does not list ", file));
    }
    SCANRIG_ASSIGN_OR_RETURN(const uint64_t h, file_hash(dir / file));
    if (hex16(h) != f[file].get<std::string>()) {
      return absl::DataLossError(absl::StrCat(file, " does not match its hash"));
    }
  }
  SCANRIG_ASSIGN_OR_RETURN(Template t, read_template(dir.string(), name));  // validates it
  SCANRIG_ASSIGN_OR_RETURN(const std::string exact, read_file((dir / kExactFile).string()));
  if (!apply_exact_bytes(exact, &t)) {
    return absl::DataLossError(absl::StrCat(kExactFile, " does not fit the template"));
  }
  if (const Status s = validate_template(t); !s.ok()) return annotate(s, "exact values");
  return t;
}

// Writes an entry into a private folder, then renames it into place (replacing a corrupt one).
Status write_entry(const Template& tmpl, const fs::path& dir, const std::string& key) {
  std::error_code ec;
  fs::create_directories(dir.parent_path(), ec);
  if (ec) {
    return absl::PermissionDeniedError(
        absl::StrCat("cannot create '", dir.parent_path().string(), "': ", ec.message()));
  }
  std::random_device rd;
  const fs::path tmp = dir.parent_path() / absl::StrCat(".tmp-", dir.filename().string(), "-",
                                                        ::getpid(), "-", hex16(rd()));
  SCANRIG_RETURN_IF_ERROR(write_template(tmpl, tmp.string()));
  if (Status s = write_file((tmp / kExactFile).string(), exact_bytes(tmpl)); !s.ok()) {
    fs::remove_all(tmp, ec);
    return s;
  }
  json files = json::object();
  for (const std::string& file :
       {tmpl.name + ".glb", tmpl.name + ".template.json", std::string(kExactFile)}) {
    SCANRIG_ASSIGN_OR_RETURN(const uint64_t h, file_hash(tmp / file));
    files[file] = hex16(h);
  }
  const json manifest = {
      {"version", kManifestVersion}, {"name", tmpl.name}, {"key", key}, {"files", files}};
  if (Status s = write_file((tmp / "manifest.json").string(), manifest.dump(1) + "\n"); !s.ok()) {
    fs::remove_all(tmp, ec);
    return s;
  }
  if (fs::exists(dir, ec)) {
    // A corrupt entry (a valid one would have been used): move it aside, then drop it.
    const fs::path stale = fs::path(tmp.string() + ".stale");
    fs::rename(dir, stale, ec);
    fs::remove_all(stale, ec);
  }
  fs::rename(tmp, dir, ec);
  if (ec) {
    // Another process may have put its (equal) entry in place first: that one is as good.
    fs::remove_all(tmp, ec);
    if (!fs::exists(dir / "manifest.json")) {
      return absl::PermissionDeniedError(absl::StrCat("cannot rename into '", dir.string(), "'"));
    }
  }
  return absl::OkStatus();
}

}  // namespace

uint64_t fnv1a64(std::string_view bytes, uint64_t hash) {
  for (const char c : bytes) {
    hash ^= static_cast<uint8_t>(c);
    hash *= 0x100000001b3ULL;
  }
  return hash;
}

std::string template_cache_dir() {
  auto env = [](const char* name) -> std::string {
    const char* v = std::getenv(name);
    return v && *v ? v : "";
  };
  if (const std::string d = env("SCANRIG_CACHE_DIR"); !d.empty()) return d == "off" ? "" : d;
  if (const std::string d = env("XDG_CACHE_HOME"); !d.empty()) {
    return (fs::path(d) / "scanrig").string();
  }
  if (const std::string d = env("HOME"); !d.empty()) {
    return (fs::path(d) / ".cache" / "scanrig").string();
  }
  return "";
}

StatusOr<Template> cached_template(const std::string& name, const std::string& key,
                                   const std::function<StatusOr<Template>()>& build,
                                   const std::string& cache_dir, TemplateCacheReport* report) {
  const Stopwatch watch;
  TemplateCacheReport local;
  TemplateCacheReport& r = report ? *report : local;
  r = TemplateCacheReport{};
  r.key = hex16(fnv1a64(key));
  auto done = [&](std::string outcome) {
    r.outcome = std::move(outcome);
    r.seconds = watch.seconds();
    spdlog::info("template {}: {} (key {}{}{}) in {:.3f} s", name, r.outcome, r.key,
                 r.path.empty() ? "" : ", " + r.path, r.note.empty() ? "" : "; " + r.note,
                 r.seconds);
  };
  const std::string memory_key = name + "/" + r.key + "/" + cache_dir;
  MemoryCache& memory = memory_cache();
  {
    const std::lock_guard<std::mutex> lock(memory.mutex);
    if (auto it = memory.entries.find(memory_key); it != memory.entries.end()) {
      Template out = *it->second;
      done("memory");
      return out;
    }
  }
  auto remember = [&](const Template& t) {
    const std::lock_guard<std::mutex> lock(memory.mutex);
    memory.entries[memory_key] = std::make_shared<const Template>(t);
  };

  const fs::path dir =
      cache_dir.empty() ? fs::path() : fs::path(cache_dir) / "templates" / (name + "-" + r.key);
  if (!dir.empty()) {
    r.path = dir.string();
    std::error_code ec;
    if (fs::exists(dir / "manifest.json", ec)) {
      StatusOr<Template> cached = read_entry(dir, name, r.key);
      if (cached.ok()) {
        remember(*cached);
        done("disk");
        return cached;
      }
      r.note = absl::StrCat("cache entry rebuilt: ", cached.status().message());
      spdlog::warn("template {}: ignoring the cache entry {}: {}", name, dir.string(),
                   std::string(cached.status().message()));
    }
  }
  SCANRIG_ASSIGN_OR_RETURN(Template built, build());
  if (!dir.empty()) {
    if (const Status s = write_entry(built, dir, r.key); !s.ok()) {
      r.note = absl::StrCat(r.note.empty() ? "" : r.note + "; ", "not cached: ", s.message());
      r.path.clear();
    } else if (StatusOr<Template> back = read_entry(dir, name, r.key); !back.ok()) {
      r.note = absl::StrCat("the entry just written does not read back: ", back.status().message());
    }
  }
  remember(built);
  done(dir.empty() ? "uncached" : "built");
  return built;
}

void clear_template_memory_cache() {
  MemoryCache& memory = memory_cache();
  const std::lock_guard<std::mutex> lock(memory.mutex);
  memory.entries.clear();
}

}  // namespace scanrig
