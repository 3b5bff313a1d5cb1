# The building blocks of the hash method added one by one: none, then the
# postponed-node register, the uncle link, the grand-uncle link and the
# t-interval mask; the stack (which has no blocks) as the line to beat.
name: building_blocks
description: >
  Cycles per ray and hash lookups per ray of the hash method as its building
  blocks are added one by one, against the stack, for each ray type.
fixed:
  scene: default
  model: cycle
  width: 64
  height: 48
  seed: 1
axes:
  ray_type: [primary, shadow, diffuse]
  method: [stack, hash]
  blocks:
    none: none
    postponed: postponed
    +uncle: postponed,uncle
    +grand_uncle: postponed,uncle,grand_uncle
    +tmask: postponed,uncle,grand_uncle,tmask
chart:
  title: Building blocks added one by one
  x: blocks
  y: [cycles_per_ray, lookups.hash / rays]
  series: method
  panels: ray_type
  ylabel: [cycles per ray, hash lookups per ray]
