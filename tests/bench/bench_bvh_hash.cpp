// Benchmark: per scene, triangles, nodes, depth, BVH build seconds, hash build
// ns per key, |D|/|T| and bits per key, for both hash schemes.
// Usage: bench_bvh_hash [--json] [--repeat N] [SCENE...]
// (default: every scene in ../shared/scenes and the procedural default).
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <iostream>

#include "bvh/bvh.h"
#include "hash/mphf.h"
#include "scene/scene.h"

using namespace ts;

int main(int argc, char** argv) {
  bool json = false;
  int repeat = 3;
  // The plain scheme grows |D| one attempt at a time and each failed attempt
  // is a full build, near quadratic at high load: minutes on the dragon.
  std::size_t plain_max_keys = 400000;
  std::vector<std::string> scenes;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--json")) json = true;
    else if (!std::strcmp(argv[i], "--repeat") && i + 1 < argc) repeat = std::max(1, std::atoi(argv[++i]));
    else if (!std::strcmp(argv[i], "--plain-max-keys") && i + 1 < argc) plain_max_keys = std::strtoull(argv[++i], nullptr, 10);
    else if (!std::strcmp(argv[i], "--help")) {
      std::puts("bench_bvh_hash [--json] [--repeat N] [--plain-max-keys N (default 400000)] [SCENE...]");
      return 0;
    } else scenes.push_back(argv[i]);
  }
  if (scenes.empty()) {
    for (const char* f : {"bunny.glb", "armadillo.glb", "buddha.glb", "conference.glb", "sponza.glb", "dragon_res2.glb",
                          "dragon.glb"}) {
      const std::string p = std::string(TRAILSIM_SHARED_SCENES) + "/" + f;
      if (std::filesystem::exists(p)) scenes.push_back(p);
    }
    scenes.push_back("default");
    scenes.push_back("grid:n=1024");
  }
  if (!json)
    std::cout << fmt::format("{:<28} {:>9} {:>9} {:>5} {:>8} | {:>6} {:>7} {:>6} {:>5} {:>3} | {:>6} {:>7} {:>6} {:>3}\n",
                             "scene", "tris", "nodes", "depth", "bvh s", "chd", "ns/key", "|D|/|T|", "b/key", "att",
                             "plain", "ns/key", "|D|/|T|", "att");
  for (const std::string& spec : scenes) {
    try {
      const Scene s = load_scene(spec);
      double best_bvh = 1e30;
      Bvh bvh;
      for (int r = 0; r < repeat; ++r) {
        bvh = build_bvh(s, BuildOptions{});
        best_bvh = std::min(best_bvh, bvh.build_seconds);
      }
      nlohmann::json row = {{"scene", spec},
                            {"triangles", s.triangle_count()},
                            {"nodes", bvh.node_count()},
                            {"depth", bvh.depth},
                            {"bvh_build_seconds", best_bvh}};
      std::string cols[2];
      for (HashScheme scheme : {HashScheme::Chd, HashScheme::Plain}) {
        HashOptions o;
        o.scheme = scheme;
        o.max_attempts = 200;
        double best = 1e30;
        PerfectHash h;
        std::string err;
        for (int r = 0; r < repeat && err.empty() && !(scheme == HashScheme::Plain && bvh.node_count() > plain_max_keys);
             ++r) {
          try {
            h = build_bvh_hash(bvh, o);
            best = std::min(best, h.build_seconds);
          } catch (const std::exception& e) {
            err = e.what();
          }
        }
        const char* name = hash_scheme_name(scheme);
        if (scheme == HashScheme::Plain && bvh.node_count() > plain_max_keys) {
          row[name] = {{"skipped", fmt::format("{} keys > --plain-max-keys {}", bvh.node_count(), plain_max_keys)}};
          cols[1] = fmt::format("skipped: {} keys > --plain-max-keys", bvh.node_count());
          continue;
        }
        if (!err.empty()) {
          row[name] = {{"error", err}};
          cols[scheme == HashScheme::Plain] = fmt::format("failed: {}", err);
          continue;
        }
        const double ns = best * 1e9 / double(h.keys());
        row[name] = {{"ns_per_key", ns},         {"d_over_t", h.d_over_t()}, {"bits_per_key", h.bits_per_key()},
                     {"attempts", h.attempts},   {"keys", h.keys()},         {"verified", h.verified},
                     {"d_entry_bits", h.d_entry_bits}};
        cols[scheme == HashScheme::Plain] =
            scheme == HashScheme::Chd
                ? fmt::format("{:>6} {:>7.1f} {:>6.3f} {:>5.1f} {:>3}", "", ns, h.d_over_t(), h.bits_per_key(), h.attempts)
                : fmt::format("{:>6} {:>7.1f} {:>6.3f} {:>3}", "", ns, h.d_over_t(), h.attempts);
      }
      if (json) {
        std::cout << row.dump() << "\n";
      } else {
        std::cout << fmt::format("{:<28} {:>9} {:>9} {:>5} {:>8.3f} | {} | {}\n",
                                 std::filesystem::path(spec).filename().string(), s.triangle_count(), bvh.node_count(),
                                 bvh.depth, best_bvh, cols[0], cols[1]);
      }
      std::cout.flush();
    } catch (const std::exception& e) {
      std::cerr << spec << ": " << e.what() << "\n";
      return 1;
    }
  }
  return 0;
}
