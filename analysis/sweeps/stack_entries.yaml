# The stack's on-chip entries (stack.onchip_entries, deeper entries spill to
# memory through the stack cache) from 4 to 64, against the hash method, which
# keeps a trail and a key instead: cycles per ray, and the per-ray state held
# on chip (state_bits_onchip: for the stack its node, stack pointer and the
# on-chip entries; for hash its trail, key and node). The hash method does not
# use the stack: its line is flat, for comparison.
name: stack_entries
description: >
  Cycles per ray and on-chip state bits per ray of the stack method at each
  stack.onchip_entries, with the hash method's line for comparison.
fixed:
  scene: default
  model: cycle
  width: 64
  height: 48
  seed: 1
  blocks: uncle,grand_uncle,postponed
axes:
  ray_type: [primary, diffuse]
  method: [stack, hash]
  stack.onchip_entries: [4, 8, 16, 32, 64]
chart:
  title: Stack on-chip entries against the hash method's state
  x: stack.onchip_entries
  y: [cycles_per_ray, state_bits_onchip]
  series: method
  panels: ray_type
  logx: 2
  ylabel: [cycles per ray, on-chip state bits per ray]
