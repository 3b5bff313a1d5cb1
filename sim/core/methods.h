#pragma once
// Traversal methods and building blocks, as tags the core dispatches on
// (STYLE.md item 4: no virtual calls on device paths).
#include <cstdint>

#include "core/platform.h"

namespace ts {

enum class Method : uint8_t {
  Stack = 0,    ///< Aila-Laine while-while, 64-entry stack, far child pushed
  Restart = 1,  ///< bit trail; backtrack by descending again from the root along the target key
  Parent = 2,   ///< bit trail; backtrack by climbing parent links, then the sibling link
  Hash = 3,     ///< bit trail and key; backtrack through the perfect hash map (Binder-Keller)
};
inline constexpr int kMethodCount = 4;

/// Building blocks of the hash method, one bit each.
enum Block : uint32_t {
  kBlockUncle = 1u << 0,       ///< uncle reference in node padding
  kBlockGrandUncle = 1u << 1,  ///< grand-uncle reference in node padding
  kBlockPostponed = 1u << 2,   ///< most recently postponed node kept in a register
  kBlockTMask = 1u << 3,       ///< discard levels with disjoint t-intervals
  kBlockResume = 1u << 4,      ///< secondary rays start in the primary ray's last node
};
inline constexpr uint32_t kAllBlocks = 0x1f;

/// How the target of a backtrack was found.
enum class Source : uint8_t {
  Postponed = 0,   ///< postponed-node register
  Uncle = 1,       ///< uncle link in the last inner node's padding
  GrandUncle = 2,  ///< grand-uncle link
  Hash = 3,        ///< hash lookup: D read, then T read
  Restart = 4,     ///< descent from the root
  Parent = 5,      ///< parent-link climb
  Stack = 6,       ///< stack pop
};
inline constexpr int kSourceCount = 7;

/// Largest tree depth each method holds in 64-bit registers. The stack has 64
/// entries and at most one push per level; the trail has one bit per level
/// below the root; a key needs one more bit than the depth.
inline constexpr uint32_t kStackEntries = 64;
inline constexpr uint32_t kTrailBits = 64;
inline constexpr uint32_t kKeyBits = 64;

/// Status of a finished traversal.
enum TraversalStatus : uint32_t {
  kStatusOk = 0,
  kStatusStackOverflow = 1,  ///< a push beyond kStackEntries
  kStatusBadTree = 2,        ///< a reference the tree does not hold (corrupt input)
};

}  // namespace ts
