// The failure atlas as a test: it fails when any outcome is "wrong" or when a
// refusal (or any outcome) changes without tests/data/atlas_expected.json
// being updated (trailsim atlas --write tests/data/atlas_expected.json).
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "test_util.h"

TEST(Atlas, MatchesTheExpectedTableAndNothingIsWrong) {
  TS_REQUIRE_SHARED_SCENES();
  const std::string cmd = std::string(TRAILSIM_BINARY) + " atlas --shared-dir " + TRAILSIM_SHARED_SCENES +
                          " --expect " + TRAILSIM_SOURCE_DIR + "/tests/data/atlas_expected.json > atlas_out.txt";
  const int rc = std::system(cmd.c_str());
  EXPECT_EQ(rc, 0) << "trailsim atlas reported a wrong outcome or a difference from the expected table; "
                      "see atlas_out.txt and the lines above";
}
