// scripts/synth.sh under the real Yosys (issue 18): the JSON it writes per
// block has the keys README.md ("RTL, co-simulation and synthesis") names,
// its counts agree with the stated convention, and `trailsim replay --synth
// DIR` (issue 16) reads that folder as it is written and takes each block's
// gate equivalents at the narrowest width that holds the unit's trail.
// Only the backtrack block is synthesized here (seconds); the hash blocks
// take minutes and are left to scripts/synth.sh itself. Skipped, saying so,
// where Yosys is not installed.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

namespace {

namespace fs = std::filesystem;

int sh(const std::string& cmd) {
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

nlohmann::json read_json(const fs::path& p) {
  std::ifstream in(p);
  EXPECT_TRUE(in.good()) << p;
  nlohmann::json j;
  if (in) in >> j;
  return j;
}

struct TempDir {
  fs::path path = fs::temp_directory_path() / fmt::format("trailsim_synth_test_{}", ::getpid());
  TempDir() { fs::create_directories(path); }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

TEST(RtlSynth, SynthScriptWritesWhatReplaySynthReads) {
  if (sh("command -v yosys > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "skipped: yosys is not installed (scripts/deps.sh installs it)";
  if (!fs::exists(TRAILSIM_BINARY)) GTEST_SKIP() << "the trailsim program is not built yet";
  const TempDir t;
  const fs::path synth = t.path / "synth";
  const std::string log = (t.path / "synth.log").string();
  ASSERT_EQ(sh(fmt::format("'{}/scripts/synth.sh' --out '{}' --widths '6 64' --blocks backtrack --jobs 2 > '{}' 2>&1",
                           TRAILSIM_SOURCE_DIR, synth.string(), log)),
            0)
      << "see " << log;

  const nlohmann::json narrow = read_json(synth / "backtrack_w6.json");
  const nlohmann::json wide = read_json(synth / "backtrack_w64.json");
  for (const nlohmann::json* j : {&narrow, &wide}) {
    ASSERT_TRUE(j->is_object());
    for (const char* k : {"block", "width", "cells", "gate_equivalents", "transistors", "logic_depth", "longest_path"})
      EXPECT_TRUE(j->contains(k)) << k;
    EXPECT_EQ((*j)["block"], "backtrack");
    ASSERT_FALSE((*j)["cells"].empty());
    EXPECT_NEAR((*j)["gate_equivalents"].get<double>(), (*j)["transistors"].get<double>() / 4.0, 0.05);
    EXPECT_GT((*j)["logic_depth"].get<int>(), 0);
    EXPECT_EQ((*j)["longest_path"]["levels"], (*j)["logic_depth"]);
    EXPECT_FALSE((*j)["longest_path"]["what"].get<std::string>().empty());
  }
  EXPECT_EQ(narrow["width"].get<int>(), 6);
  EXPECT_EQ(narrow["trail_bits"].get<int>(), 6);
  EXPECT_EQ(narrow["key_bits"].get<int>(), 7);
  EXPECT_EQ(wide["trail_bits"].get<int>(), 64);
  // A wider trail: more gates and a deeper ctz.
  EXPECT_GT(wide["gate_equivalents"].get<double>(), 4 * narrow["gate_equivalents"].get<double>());
  EXPECT_GT(wide["logic_depth"].get<int>(), narrow["logic_depth"].get<int>());
  // The summary is apart from the block reports replay reads.
  EXPECT_TRUE(fs::exists(synth / "summary" / "summary.json"));
  EXPECT_TRUE(fs::exists(synth / "summary" / "summary.md"));
  EXPECT_FALSE(fs::exists(synth / "summary.json"));

  // A hash trace of the procedural scene (a 22-bit trail) replayed with the folder.
  const fs::path trace = t.path / "t.trace";
  const fs::path out = t.path / "replay.json";
  ASSERT_EQ(sh(fmt::format("'{}' capture default -o '{}' --method hash --width 16 --height 16 > /dev/null",
                           TRAILSIM_BINARY, trace.string())),
            0);
  ASSERT_EQ(sh(fmt::format("'{}' replay '{}' --model cycle --json --quiet --synth '{}' > '{}'", TRAILSIM_BINARY,
                           trace.string(), synth.string(), out.string())),
            0);
  const nlohmann::json r = read_json(out);
  const uint32_t trail = r["registers"]["trail"]["bits"].get<uint32_t>();
  ASSERT_GT(trail, 6u);
  const nlohmann::json& logic = r["area"]["logic"];
  ASSERT_TRUE(logic.contains("blocks")) << r["area"].dump();
  const nlohmann::json& bt = logic["blocks"]["backtrack"];
  EXPECT_EQ(bt["width"].get<int>(), 64);
  EXPECT_DOUBLE_EQ(bt["gate_equivalents"].get<double>(), wide["gate_equivalents"].get<double>());
  EXPECT_EQ(bt["logic_depth"], wide["logic_depth"]);
  EXPECT_DOUBLE_EQ(logic["gate_equivalents"].get<double>(), wide["gate_equivalents"].get<double>());
  EXPECT_GT(r["area"]["logic_mm2"].get<double>(), 0.0);
}

}  // namespace
