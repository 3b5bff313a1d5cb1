// trailsim_trace_compare A B: do two traces (typically a GPU capture and the
// host capture of the same rays) hold the same rays, results and event
// streams? SM ids and clocks are ignored, and so is the producer and device
// part of the header; what was traced (scene fingerprints, method, blocks,
// rays) must agree. Exit code 0: same; 1: different; 2: a file could not be
// read.
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "core/error.h"
#include "cuda/compare.h"
#include "traces/trace.h"

namespace {

using namespace ts;

/// Reads a trace ray by ray, whatever its chunk size.
class RayCursor {
 public:
  explicit RayCursor(const TraceReader& r) : r_(r) {}
  /// False at the end of the trace.
  bool next(const RayRecord** rec, std::span<const Event>* ev) {
    while (k_ >= chunk_.rays.size()) {
      if (c_ >= r_.chunk_count()) return false;
      r_.read_chunk(c_++, chunk_);
      k_ = 0;
    }
    *rec = &chunk_.rays[k_];
    *ev = chunk_.events_of(k_);
    ++k_;
    return true;
  }

 private:
  const TraceReader& r_;
  TraceChunk chunk_;
  std::size_t c_ = 0, k_ = 0;
};

/// The header fields that say what was traced; producer, device and version
/// fields are left out on purpose.
std::vector<std::string> header_differences(const TraceHeader& a, const TraceHeader& b) {
  std::vector<std::string> d;
  auto cmp = [&](const char* name, const auto& x, const auto& y) {
    if (!(x == y)) d.push_back(fmt::format("header {}: {} against {}", name, x, y));
  };
  cmp("scene", a.scene, b.scene);
  cmp("bvh_fingerprint", a.bvh_fingerprint, b.bvh_fingerprint);
  cmp("hash_fingerprint", a.hash_fingerprint, b.hash_fingerprint);
  cmp("depth", a.depth, b.depth);
  cmp("inner_nodes", a.inner_nodes, b.inner_nodes);
  cmp("leaves", a.leaves, b.leaves);
  cmp("triangles", a.triangles, b.triangles);
  cmp("method", a.method, b.method);
  cmp("blocks", a.blocks, b.blocks);
  cmp("ray_type", a.ray_type, b.ray_type);
  cmp("ray_count", a.ray_count, b.ray_count);
  cmp("seed", a.seed, b.seed);
  cmp("width", a.width, b.width);
  cmp("height", a.height, b.height);
  cmp("spp", a.spp, b.spp);
  return d;
}

int run(const std::string& pa, const std::string& pb, bool json, unsigned max_report) {
  const TraceReader a(pa), b(pb);
  std::vector<std::string> diffs = header_differences(a.header(), b.header());
  const bool header_ok = diffs.empty();
  uint64_t rays = 0, events = 0, bad_rays = 0;
  bool length_ok = true;
  if (header_ok) {
    RayCursor ca(a), cb(b);
    for (;;) {
      const RayRecord *ra = nullptr, *rb = nullptr;
      std::span<const Event> ea, eb;
      const bool ha = ca.next(&ra, &ea), hb = cb.next(&rb, &eb);
      if (!ha || !hb) {
        if (ha != hb) {
          length_ok = false;
          diffs.push_back(fmt::format("{} ends after {} rays, the other goes on", ha ? pb : pa, rays));
        }
        break;
      }
      const std::string why = cuda::compare_ray(*ra, ea, *rb, eb);
      if (!why.empty()) {
        ++bad_rays;
        if (diffs.size() < max_report) diffs.push_back(fmt::format("ray {}: {}", rays, why));
      }
      ++rays;
      events += ea.size();
    }
  }
  const bool same = header_ok && length_ok && bad_rays == 0;
  if (json) {
    nlohmann::json j = {{"a", pa},
                        {"b", pb},
                        {"producer_a", a.header().producer},
                        {"producer_b", b.header().producer},
                        {"same", same},
                        {"header_same", header_ok},
                        {"rays", rays},
                        {"events", events},
                        {"mismatched_rays", bad_rays},
                        {"differences", diffs}};
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << fmt::format("{} ({}) against {} ({}): {} rays, {} events: {}\n", pa, a.header().producer, pb,
                             b.header().producer, rays, events,
                             same ? "same" : fmt::format("DIFFERENT ({} rays differ)", bad_rays));
    for (const std::string& d : diffs) std::cout << "  " << d << "\n";
  }
  return same ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Compare two trailsim traces: rays, results and event streams, ignoring SM ids and clocks"};
  std::string a, b;
  bool json = false;
  unsigned max_report = 10;
  app.add_option("a", a, "first trace")->required();
  app.add_option("b", b, "second trace")->required();
  app.add_flag("--json", json, "print one JSON object");
  app.add_option("--max-report", max_report, "differences listed at most")->capture_default_str();
  try {
    app.parse(argc, argv);
    return run(a, b, json, max_report);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "trailsim_trace_compare: error: %s\n", e.what());
    return 2;
  }
}
