#pragma once
// Area and energy of the configured unit: consistent estimates for comparing
// designs with one another, not sign-off figures. Every figure is a cost.*
// parameter of params.def with its published source (CACTI 7.0 at 45 nm for
// SRAM area, Horowitz ISSCC 2014 or CACTI for SRAM access energy, Horowitz
// for DRAM energy, the NanGate 45 nm NAND2 for a gate equivalent).
//
// Area: each storage structure (unit_storage) is an SRAM array of its bits;
// its area is bits x the area per bit CACTI gives an array of that size
// (log-log interpolated between the five capacities of params.def, the end
// capacities' figure outside them). Logic is counted only from synthesis
// reports (Yosys JSONs, `replay --synth DIR`): gate equivalents x cost.ge_um2.
//
// Energy: per structure, reads and writes counted from the replay's
// statistics, each access charged per started 64 bits at the energy of a
// 64-bit access to an array of that size (log-log interpolated; outside the
// figures' capacities, extrapolated along the nearest segment); plus every
// byte moved to or from memory at cost.dram_pj_per_byte. Dynamic energy only:
// no leakage, no wires between structures, no arithmetic, no queues.
#include <cstdint>
#include <map>
#include <string>

#include <nlohmann/json.hpp>

#include "rtl_model/config/config.h"
#include "rtl_model/unit/storage.h"
#include "rtl_model/unit/trace_info.h"

namespace ts::rtl {

/// Accesses to one structure: how many, and how many 64-bit words they moved.
struct Access {
  uint64_t reads = 0, writes = 0;
  uint64_t read_words = 0, write_words = 0;
};

/// What a replay did to each storage structure (keys: Storage item names)
/// and to memory.
struct CostActivity {
  uint64_t rays = 0;
  std::map<std::string, Access> by_structure;
  uint64_t dram_bytes = 0;
  std::string how;  ///< how the counts were derived, for the JSON
};

/// CostActivity from a cycle-model or functional-model result (their JSON), for
/// the unit `c` describes. UserError when a count it needs is missing.
CostActivity activity_from_stats(const nlohmann::json& result, const TraceInfo& t, const Storage& st, const Config& c);

/// Area per bit (um^2) of an SRAM array of `bits`, from the cost.cacti.* figures.
double sram_um2_per_bit(uint64_t bits, const Config& c);
/// Energy (pJ) of one 64-bit read or write of an SRAM array of `bits`
/// (cost.sram_energy: Horowitz's figures, taken for writes too, or CACTI's).
double sram_pj_per_64b(uint64_t bits, bool write, const Config& c);

/// Logic of the blocks synthesized into `dir` (issue 18's scripts/synth.sh:
/// DIR/<block>_w<width>.json with block, width, gate_equivalents, ...): per
/// block the report at the unit's trail width, else the narrowest wider one
/// (said so). Blocks named *hash* count for the hash method only. UserError
/// when DIR holds no report, or none wide enough for a block.
nlohmann::json synth_logic(const std::string& dir, const TraceInfo& t, uint32_t trail_bits, const Config& c);

/// {"node_nm", "total_mm2", "storage_mm2", "logic_mm2", "by_structure", "logic", "note"};
/// `logic` is synth_logic's result or null (then logic is not counted, and said so).
nlohmann::json area_json(const Storage& st, const Config& c, const nlohmann::json& logic);

/// {"node_nm", "per_ray_pj", "total_pj", "sram_pj", "dram_pj", "by_structure", "dram", "model", "note"}.
nlohmann::json energy_json(const Storage& st, const CostActivity& a, const Config& c);

/// Adds "slots", "storage", "area" (storage only; cmd_replay adds --synth's
/// logic), "energy" (from the result's counts when `with_energy`, else a note
/// saying why not) and "throughput" to a model's result `j` (which holds
/// "rays_per_cycle"). `c` is the configuration the model ran (with_slots).
void add_cost_report(nlohmann::json& j, const TraceInfo& t, const RegisterWidths& w, const Config& c,
                     const SlotChoice& s, bool with_energy);

/// Rays per second at unit.clock_mhz for unit.count units: {"clock_mhz", "units", "rays_per_second", "why"}.
nlohmann::json throughput_json(double rays_per_cycle, const Config& c);

}  // namespace ts::rtl
