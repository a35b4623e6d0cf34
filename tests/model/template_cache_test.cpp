// The template cache: built once, then from memory, then from disk; a corrupt entry is rebuilt.
#include "model/template_cache.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include "model/mannequin.h"
#include "model/template.h"

namespace scanrig {
namespace {

namespace fs = std::filesystem;

// The generated mannequin with its pelt UV, built without any cache.
const Template& mannequin_uncached() {
  static const Template t = [] {
    Template m = make_mannequin();
    EXPECT_TRUE(apply_humanoid_pelt_uv(&m).ok()) << "pelt UV of the mannequin";
    return m;
  }();
  return t;
}

// An empty cache folder, an empty memory cache, and a builder that counts its calls.
struct FreshCache {
  explicit FreshCache(const std::string& label)
      : dir(fs::temp_directory_path() /
            ("scanrig_cache_test_" + std::to_string(::getpid()) + "_" + label)) {
    fs::remove_all(dir);
    clear_template_memory_cache();
  }
  ~FreshCache() { fs::remove_all(dir); }
  std::function<StatusOr<Template>()> counting_build() {
    return [this]() -> StatusOr<Template> {
      ++builds;
      return mannequin_uncached();
    };
  }
  fs::path dir;
  int builds = 0;
};

TEST(TemplateCache, BuildsOnceThenHitsMemoryThenDisk) {
  FreshCache cache("hits");
  const fs::path& dir = cache.dir;
  const auto build = cache.counting_build();
  TemplateCacheReport r;
  StatusOr<Template> first = cached_template("mannequin", "test v1", build, dir.string(), &r);
  ASSERT_TRUE(first.ok()) << first.status();
  EXPECT_EQ(r.outcome, "built") << "an empty cache builds";
  EXPECT_TRUE(r.note.empty()) << r.note;
  EXPECT_TRUE(fs::exists(fs::path(r.path) / "manifest.json")) << "no entry written at " << r.path;

  StatusOr<Template> second = cached_template("mannequin", "test v1", build, dir.string(), &r);
  ASSERT_TRUE(second.ok()) << second.status();
  EXPECT_EQ(r.outcome, "memory") << "the second call in one process";

  clear_template_memory_cache();  // as a new process would start
  StatusOr<Template> third = cached_template("mannequin", "test v1", build, dir.string(), &r);
  ASSERT_TRUE(third.ok()) << third.status();
  EXPECT_EQ(r.outcome, "disk") << "a new process reads the entry";
  EXPECT_EQ(cache.builds, 1) << "the generator ran more than once";

  // A hit gives the built template bit for bit (the glb's floats are not what a job gets).
  const Template& ref = mannequin_uncached();
  for (const Template* t : {&*first, &*third}) {
    ASSERT_EQ(t->mesh.positions.size(), ref.mesh.positions.size()) << "vertex count";
    for (size_t i = 0; i < ref.mesh.positions.size(); ++i) {
      ASSERT_EQ(t->mesh.positions[i].x, ref.mesh.positions[i].x) << "position " << i;
      ASSERT_EQ(t->mesh.positions[i].z, ref.mesh.positions[i].z) << "position " << i;
      ASSERT_EQ(t->mesh.normals[i].y, ref.mesh.normals[i].y) << "normal " << i;
      ASSERT_EQ(t->mesh.skin[i].weight, ref.mesh.skin[i].weight) << "weights " << i;
      ASSERT_EQ(t->mesh.skin[i].bone, ref.mesh.skin[i].bone) << "bones " << i;
    }
    ASSERT_EQ(t->mesh.uvs.size(), ref.mesh.uvs.size()) << "UV count";
    for (size_t i = 0; i < ref.mesh.uvs.size(); ++i) {
      ASSERT_EQ(t->mesh.uvs[i].x, ref.mesh.uvs[i].x) << "uv " << i;
    }
    EXPECT_EQ(t->mesh.uv_faces, ref.mesh.uv_faces) << "UV faces";
    EXPECT_EQ(t->mesh.faces, ref.mesh.faces) << "faces";
    for (int j = 0; j < kJointCount; ++j) {
      EXPECT_EQ(t->skeleton.joints[j].rest_position.y, ref.skeleton.joints[j].rest_position.y)
          << "joint " << j;
    }
    ASSERT_EQ(t->skeleton.sites.size(), ref.skeleton.sites.size()) << "sites";
    EXPECT_EQ(t->skeleton.sites[0].rest_position.x, ref.skeleton.sites[0].rest_position.x)
        << "site 0";
    ASSERT_EQ(t->landmarks.size(), ref.landmarks.size()) << "landmarks";
  }

  TemplateCacheReport other;
  ASSERT_TRUE(cached_template("mannequin", "test v2", build, dir.string(), &other).ok());
  EXPECT_EQ(other.outcome, "built") << "another generator version is another entry";
  EXPECT_NE(other.key, r.key) << "keys of different parameters collide";
}

TEST(TemplateCache, CorruptEntryIsRebuiltNotTrusted) {
  FreshCache cache("corrupt");
  const fs::path& dir = cache.dir;
  const auto build = cache.counting_build();
  TemplateCacheReport r;
  ASSERT_TRUE(cached_template("mannequin", "corrupt", build, dir.string(), &r).ok());
  const fs::path entry = r.path;
  {
    // Flip bytes in the middle of the glb (positions): still parseable, wrong content.
    std::fstream f(entry / "mannequin.glb", std::ios::binary | std::ios::in | std::ios::out);
    f.seekp(static_cast<std::streamoff>(fs::file_size(entry / "mannequin.glb") / 2));
    f.write("\x7f\x7f\x7f\x7f", 4);
  }
  clear_template_memory_cache();
  StatusOr<Template> again = cached_template("mannequin", "corrupt", build, dir.string(), &r);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(r.outcome, "built") << "a corrupt entry was trusted";
  EXPECT_NE(r.note.find("hash"), std::string::npos) << "the note says why: " << r.note;
  EXPECT_EQ(cache.builds, 2) << "the corrupt entry was not rebuilt";

  std::ofstream(entry / "manifest.json") << "{ not json";
  clear_template_memory_cache();
  ASSERT_TRUE(cached_template("mannequin", "corrupt", build, dir.string(), &r).ok());
  EXPECT_EQ(r.outcome, "built") << "a truncated manifest was trusted";
  clear_template_memory_cache();
  ASSERT_TRUE(cached_template("mannequin", "corrupt", build, dir.string(), &r).ok());
  EXPECT_EQ(r.outcome, "disk") << "the rebuilt entry is used again";
}

TEST(TemplateCache, FolderFollowsTheEnvironment) {
  ::setenv("SCANRIG_CACHE_DIR", "/tmp/x", 1);
  EXPECT_EQ(template_cache_dir(), "/tmp/x") << "SCANRIG_CACHE_DIR first";
  ::setenv("SCANRIG_CACHE_DIR", "off", 1);
  EXPECT_EQ(template_cache_dir(), "") << "off disables the disk cache";
  ::unsetenv("SCANRIG_CACHE_DIR");
  ::setenv("XDG_CACHE_HOME", "/tmp/xdg", 1);
  EXPECT_EQ(template_cache_dir(), "/tmp/xdg/scanrig") << "then XDG_CACHE_HOME";
  ::unsetenv("XDG_CACHE_HOME");
}

}  // namespace
}  // namespace scanrig
