# How many rays must be in flight to hide the memory latency? unit.ray_slots
# (entries of the slot table, each holding one ray's registers; default 32)
# from 1 to 64, for every method.
name: rays_in_flight
description: >
  Cycles per ray against unit.ray_slots (rays in flight) for stack, restart,
  parent and hash, primary and diffuse rays.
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
  unit.ray_slots: [1, 2, 4, 8, 16, 32, 64]
chart:
  title: Cycles per ray against rays in flight
  x: unit.ray_slots
  y: cycles_per_ray
  series: method
  panels: ray_type
  logx: 2
  logy: true
  xlabel: unit.ray_slots (rays in flight)
