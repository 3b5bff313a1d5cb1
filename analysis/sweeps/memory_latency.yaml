# What if memory is slower? Cycles per ray of every method as the latency from
# a cache miss to its data goes from 100 to 800 cycles (default 200).
#   ./scripts/sweep.sh memory_latency
#   ./scripts/sweep.sh memory_latency --scene ../shared/scenes/conference.glb --width 128 --height 96
name: memory_latency
description: >
  Cycles per ray of stack, restart, parent and hash (uncle, grand uncle,
  postponed) against memory.latency, primary and diffuse rays.
fixed:
  scene: default
  model: cycle
  width: 64
  height: 48
  seed: 1
  blocks: uncle,grand_uncle,postponed
axes:
  ray_type: [primary, diffuse]
  method: [stack, restart, parent, hash]
  memory.latency: [100, 200, 400, 800]
chart:
  title: Cycles per ray against memory latency
  x: memory.latency
  y: cycles_per_ray
  series: method
  panels: ray_type
  logx: true
  xlabel: memory.latency (cycles from a miss to its data)
