# Hash tables (D and T) on chip or through the memory system: hash.placement
# sram (on-chip, hash.sram_latency per read) against memory (through the hash
# cache), as memory latency grows, with and without the blocks that avoid
# lookups. placement sram needs the tables to fit into hash.sram_kib; the
# 16 MiB here hold the tables of every scene in ../shared/scenes (trailsim
# refuses the point, and says how much is needed, when they do not fit).
name: hash_placement
description: >
  Cycles per ray of the hash method with D and T on chip (sram) or in memory,
  against memory.latency, with no blocks and with uncle, grand uncle and
  postponed.
fixed:
  scene: default
  model: cycle
  width: 64
  height: 48
  seed: 1
  method: hash
  hash.sram_kib: 16384
axes:
  ray_type: [primary, diffuse]
  blocks:
    no blocks: none
    uncle+grand_uncle+postponed: uncle,grand_uncle,postponed
  hash.placement: [memory, sram]
  memory.latency: [100, 200, 400, 800]
chart:
  title: Hash tables on chip (sram) or through memory
  x: memory.latency
  y: cycles_per_ray
  series: [hash.placement, blocks]
  panels: ray_type
  logx: true
