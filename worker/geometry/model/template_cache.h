#pragma once
// Generated templates are built once: kept in the process across jobs and on disk across
// processes, keyed by a hash of the generator's version and parameters (the mannequin's code
// version; the MakeHuman importer's version, settings and input files' bytes). A job then loads
// the template in milliseconds instead of generating it and cutting its pelt UV again.
//
//   TemplateCacheReport cache;
//   StatusOr<Template> t = cached_template("mannequin", key, [] { return build(); }, &cache);
//   spdlog::info("template {}: {}", t->name, cache.outcome);  // "memory", "disk" or "built"
//
// On disk: DIR/templates/NAME-KEY/ holds NAME.glb + NAME.template.json (the template format,
// model/TEMPLATE_FORMAT.md), exact.bin (the doubles the glb stores as floats) and
// manifest.json (key and a hash of each file's bytes). Entries are written into a private
// folder and renamed into place, so a reader sees all or nothing; an entry that fails its
// hashes or the template's own validation is rebuilt, never trusted. A job sees the same
// template, bit for bit, whether the cache hit or missed.
#include <cstdint>
#include <functional>
#include <string>

#include "core/status.h"
#include "model/template.h"

namespace scanrig {

/// How a template was obtained, for the job's report and log.
struct TemplateCacheReport {
  std::string outcome;  ///< "memory", "disk", "built" or "uncached" (no cache folder)
  std::string key;      ///< 16 hex digits
  std::string path;     ///< the disk entry ("" without one)
  /// Why the disk entry was not used or not written ("" when all went well): a corrupt entry,
  /// an unwritable folder. The template is still returned.
  std::string note;
  double seconds = 0;  ///< to obtain the template, including building it
};

/// The cache folder: $SCANRIG_CACHE_DIR, else $XDG_CACHE_HOME/scanrig, else
/// $HOME/.cache/scanrig; "" when none of them is set. SCANRIG_CACHE_DIR=off disables the disk
/// cache.
std::string template_cache_dir();

/// 64-bit FNV-1a of `bytes`, continuing from `hash` (for cache keys).
uint64_t fnv1a64(std::string_view bytes, uint64_t hash = 0xcbf29ce484222325ULL);

/// The template `name` for `key` (a description of generator version and parameters; hashed):
/// from this process's memory, else the disk cache in `cache_dir` ("" = no disk cache), else
/// `build()`, which is then stored in both. Fails only if `build` fails.
StatusOr<Template> cached_template(const std::string& name, const std::string& key,
                                   const std::function<StatusOr<Template>()>& build,
                                   const std::string& cache_dir,
                                   TemplateCacheReport* report = nullptr);

/// Forgets the templates kept in this process's memory (tests).
void clear_template_memory_cache();

}  // namespace scanrig
