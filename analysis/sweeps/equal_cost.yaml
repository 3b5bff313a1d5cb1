# Which method is faster at the same silicon? Every method gets the same
# on-chip ray-state budget (unit.state_budget_bits) and as many slots as fit:
# floor(budget / bits per ray), where a ray's bits are unit.ray_data_bits
# (390: the ray itself, the same for all) plus the method's registers sized
# from the trace (the stack's: node, stack pointer and its 8 on-chip entries).
# Budgets from 2 Kbit (a few slots, where rays in flight are the limit) to
# 2 Mbit (the register file of one Maxwell SM).
#
# The stack's spill cache is set to 0 here: its default 8 KiB (69 Kbit with
# tags) would take the whole of the smaller budgets by itself (with
# unit.budget_counts_stack_cache = 1 it counts inside the budget), so spills
# go straight to memory. `--set cache.stack.size_kib=8` puts it back; budgets
# under about 70 Kbit are then refused for the stack, with the bits needed.
# Rays per second at unit.clock_mhz (1000 MHz, the Titan X's base clock) for
# one unit.
name: equal_cost
description: >
  Cycles per ray and rays per second of stack, restart, parent and hash
  (default blocks) at equal on-chip ray-state budgets, 2 Kbit to 2 Mbit, per
  ray type.
fixed:
  scene: default
  model: cycle
  width: 64
  height: 48
  seed: 1
  blocks: uncle,grand_uncle,postponed
  cache.stack.size_kib: 0
axes:
  ray_type: [primary, shadow, diffuse]
  method: [stack, restart, parent, hash]
  unit.state_budget_bits: [2048, 4096, 8192, 16384, 32768, 65536, 262144, 2097152]
charts:
  - name: equal_cost
    title: Cycles per ray and rays per second at equal on-chip ray state
    x: unit.state_budget_bits
    y: [cycles_per_ray, throughput.rays_per_second]
    series: method
    panels: ray_type
    logx: 2
    logy: true
    xlabel: unit.state_budget_bits (on-chip ray state, bits)
    ylabel: [cycles per ray, rays per second at 1000 MHz]
  - name: equal_cost_slots
    title: Slots that fit in the budget
    x: unit.state_budget_bits
    y: slots.count
    series: method
    panels: ray_type
    logx: 2
    logy: true
    xlabel: unit.state_budget_bits (bits)
    ylabel: slots (rays in flight)
