#pragma once
// Packing a field into a Verilated model's wide port (a VlWide: 32-bit
// words, bit 0 in word 0): the RTL's reply lanes are flat vectors, lane i in
// bits [i * width, (i + 1) * width).
#include <cstdint>

#include "verilated.h"

namespace ts::rtl {

template <std::size_t N>
inline void set_bits(VlWide<N>& w, unsigned lsb, unsigned width, uint64_t v) {
  for (unsigned b = 0; b < width;) {
    const unsigned word = (lsb + b) / 32, off = (lsb + b) % 32;
    const unsigned take = width - b < 32 - off ? width - b : 32 - off;
    const uint32_t mask = take == 32 ? ~0u : ((1u << take) - 1u) << off;
    w[word] = (w[word] & ~mask) | ((static_cast<uint32_t>(v >> b) << off) & mask);
    b += take;
  }
}

}  // namespace ts::rtl
