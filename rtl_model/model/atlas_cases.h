#pragma once
// The unit models' rows of the failure atlas (golden/atlas.h): where the
// functional, cycle and sampled models refuse a trace (registers narrower
// than the tree needs) or could be wrong (the sampled model's interval on
// heavy-tailed scenes). Call once before run_atlas.

namespace ts::rtl {

void register_model_atlas_cases();

}  // namespace ts::rtl
