// bt_unit: the backtrack unit of the traversal unit, as the cycle model
// (rtl_model/backtrack/impl/backtrack_unit.cpp) times it, with the registers
// it computes from.
//
//   register file: per ray slot the bit trail and key, the postponed-node
//     register (valid, key, reference), the key of the last fetched inner
//     node and the uncle and grand-uncle references of its padding (bt_ray's
//     registers), and for the stack baseline an on-chip stack of cfg_onchip
//     entries and its depth (bt_stack's). Other units write it through the
//     command port (a ray starts, a node is fetched, a descent, a t-interval
//     cull: bt_regs_next); commands take effect in any clock edge, with or
//     without `en`.
//   compute pipeline: LAT stages. A backtrack enters from `in` (one a cycle);
//     in its first cycle bt_core computes n = ctz(trail), the new trail and
//     key and where the target is, and the result is written back (stack:
//     the pop); after LAT cycles it is routed: to the hash pipeline (`hq`),
//     to a walk (a spilled stack entry, read through `wr`), or done (`ret`).
//   walk: one read request a cycle (valid/ready: the memory system takes it
//     or refuses it); replies come back on `wresp` lanes, up to LANES a
//     cycle, packed, in the order the memory system returns them.
//
// Everything but the command port advances only in cycles with `en` high,
// so a co-simulation can apply commands between cycles. Same-cycle
// behaviour follows the C++ unit step by step: replies, then the routed
// result, enter the done FIFO in that order; a routed walk can issue its
// read, and a routed result can leave, in the cycle it is routed.
module bt_unit #(
    parameter int TW = 64,     // trail bits
    parameter int KW = 64,     // key bits
    parameter int RW = 32,     // node-reference bits
    parameter int SLOTS = 256, // ray slots the register file holds
    parameter int LAT = 1,     // backtrack.latency
    parameter int MAXN = 64,   // on-chip stack entries the register file holds per slot
    parameter int LANES = 16,  // walk replies taken per cycle
    localparam int SW = (SLOTS <= 1) ? 1 : $clog2(SLOTS),
    localparam int NW = $clog2(TW + 1),
    localparam int LW = $clog2(LANES + 1),
    localparam int RPW = $clog2(LANES + 2),
    localparam int CW = $clog2(SLOTS + 1),
    localparam int MW = (MAXN <= 1) ? 1 : $clog2(MAXN)
) (
    input  logic          clk,
    input  logic          rst,
    input  logic          en,
    // Configuration, constant during a run.
    input  logic          cfg_stack,       // the stack baseline (else the hash method)
    input  logic          cfg_use_post,
    input  logic          cfg_use_uncle,
    input  logic          cfg_use_gu,
    input  logic [6:0]    cfg_onchip,      // stack entries on chip, at most MAXN
    input  logic [63:0]   cfg_stack_base,  // byte address of slot 0's spill area
    input  logic [4:0]    cfg_stack_bytes, // bytes of a spilled entry
    // Register-file commands.
    input  logic          cmd_valid,
    input  logic [2:0]    cmd_op,          // 0 reset, 1 load (resume), 2 fetch, 3 descend, 4 t-mask cull
    input  logic [SW-1:0] cmd_slot,
    input  logic [63:0]   cmd_a,           // load: key; descend: bit 0 child, bit 1 both hit; cull: bits
    input  logic [63:0]   cmd_b,           // load: trail
    input  logic [RW-1:0] cmd_r0,          // fetch: uncle reference; descend: the other child
    input  logic [RW-1:0] cmd_r1,          // fetch: grand-uncle reference
    output logic          spill_valid,     // this descend's push goes past the on-chip entries
    output logic [5:0]    spill_index,     // the stack entry it writes
    // A backtrack to compute.
    input  logic          in_valid,
    input  logic [SW-1:0] in_slot,
    output logic          in_ready,
    // The result the last pipeline stage routes in this cycle.
    output logic          rt_valid,
    output logic [SW-1:0] rt_slot,
    output logic [2:0]    rt_src,          // Source: 0 postponed, 1 uncle, 2 grand uncle, 3 hash, 6 stack
    output logic [NW-1:0] rt_n,
    output logic [KW-1:0] rt_key,
    output logic [TW-1:0] rt_trail,
    output logic          rt_empty,        // the trail was empty (a bug upstream: nothing to backtrack to)
    output logic          rt_spilled,
    // Walk reads.
    output logic          wr_valid,
    output logic [SW-1:0] wr_slot,
    output logic [63:0]   wr_addr,
    input  logic          wr_ready,
    input  logic [LW-1:0] wresp_n,
    input  logic [LANES*SW-1:0] wresp_slot,  // lane i in bits [i*SW +: SW]
    input  logic [LANES*RW-1:0] wresp_data,  // lane i in bits [i*RW +: RW]
    // Done: back to the dispatcher, with the target's reference.
    output logic          ret_valid,
    output logic [SW-1:0] ret_slot,
    output logic [RW-1:0] ret_ref,
    input  logic          ret_ready,
    // To the hash lookup pipeline.
    output logic          hq_valid,
    output logic [SW-1:0] hq_slot,
    output logic [KW-1:0] hq_key,
    input  logic          hq_ready,
    // State held (before this cycle's edge), for the accounting.
    output logic          pipe_busy,
    output logic [CW-1:0] walk_count,
    output logic [CW-1:0] ret_count,
    output logic [CW-1:0] hq_count
);
  // ---- Register file ----
  logic [TW-1:0] trail_q[SLOTS];
  logic [KW-1:0] key_q[SLOTS];
  logic          pv_q[SLOTS];
  logic [KW-1:0] pk_q[SLOTS];
  logic [RW-1:0] pr_q[SLOTS];
  logic [KW-1:0] pad_q[SLOTS];
  logic [RW-1:0] ur_q[SLOTS];
  logic [RW-1:0] gr_q[SLOTS];
  logic [6:0]    sp_q[SLOTS];
  logic [RW-1:0] stk_q[SLOTS][MAXN];

  // ---- The computation of an entering backtrack ----
  logic [TW-1:0] c_trail;
  logic [KW-1:0] c_key;
  logic          c_empty, c_post_hit;
  logic [NW-1:0] c_n;
  logic [TW-1:0] c_trail_out;
  logic [KW-1:0] c_key_out;
  logic [1:0]    c_src2;
  assign c_trail = trail_q[in_slot];
  assign c_key = key_q[in_slot];

  bt_core #(.TW(TW), .KW(KW)) core (
      .trail(c_trail), .key(c_key), .post_valid(pv_q[in_slot]), .post_key(pk_q[in_slot]), .pad_key(pad_q[in_slot]),
      .use_post(cfg_use_post), .use_uncle(cfg_use_uncle), .use_gu(cfg_use_gu), .empty(c_empty), .n(c_n),
      .trail_out(c_trail_out), .key_out(c_key_out), .src(c_src2), .post_hit(c_post_hit));

  // Stack pop: the entry below the top; spilled when past the on-chip ones.
  logic [6:0]    pop_sp;
  logic          pop_spilled;
  logic [RW-1:0] pop_ref;
  logic [63:0]   pop_addr;
  assign pop_sp = sp_q[in_slot] - 7'd1;
  assign pop_spilled = pop_sp >= cfg_onchip;
  assign pop_ref = stk_q[in_slot][pop_sp[MW-1:0]];
  // Slot s owns 64 entries (kStackEntries): entry i of slot s is entry 64 s + i.
  assign pop_addr = cfg_stack_base + 64'({in_slot, pop_sp[5:0]}) * 64'(cfg_stack_bytes);

  logic [RW-1:0] c_ref;
  always_comb begin
    case (c_src2)
      2'd0: c_ref = pr_q[in_slot];
      2'd1: c_ref = ur_q[in_slot];
      2'd2: c_ref = gr_q[in_slot];
      default: c_ref = '0;
    endcase
    if (cfg_stack) c_ref = pop_ref;
  end

  // ---- Pipeline: LAT stages, one field array each ----
  logic          sv_q[LAT];
  logic [SW-1:0] ss_q[LAT];
  logic [2:0]    ssrc_q[LAT];
  logic [NW-1:0] sn_q[LAT];
  logic [KW-1:0] sk_q[LAT];
  logic [TW-1:0] st_q[LAT];
  logic [RW-1:0] sr_q[LAT];
  logic          se_q[LAT];
  logic          sp_spill_q[LAT];
  logic [63:0]   sa_q[LAT];
  logic issue;
  assign in_ready = 1'b1;  // one a cycle; nothing downstream holds the pipeline
  assign issue = en & in_valid;

  logic          last_valid, last_empty, last_spilled;
  logic [SW-1:0] last_slot;
  logic [2:0]    last_src;
  logic [KW-1:0] last_key;
  logic [RW-1:0] last_ref;
  logic [63:0]   last_addr;
  assign last_valid = sv_q[LAT-1];
  assign last_slot = ss_q[LAT-1];
  assign last_src = ssrc_q[LAT-1];
  assign last_key = sk_q[LAT-1];
  assign last_ref = sr_q[LAT-1];
  assign last_empty = se_q[LAT-1];
  assign last_spilled = sp_spill_q[LAT-1];
  assign last_addr = sa_q[LAT-1];
  assign rt_valid = last_valid;
  assign rt_slot = last_slot;
  assign rt_src = last_src;
  assign rt_n = sn_q[LAT-1];
  assign rt_key = last_key;
  assign rt_trail = st_q[LAT-1];
  assign rt_empty = last_empty;
  assign rt_spilled = last_spilled;
  logic pipe_any;
  always_comb begin
    pipe_any = 1'b0;
    for (int i = 0; i < LAT; i++) pipe_any = pipe_any | sv_q[i];
  end
  assign pipe_busy = pipe_any;

  // Routing of the last stage.
  logic to_walk, to_hash, to_ret;
  assign to_walk = last_valid & cfg_stack & last_spilled;
  assign to_hash = last_valid & ~cfg_stack & (last_src == 3'd3);
  assign to_ret = last_valid & ~to_walk & ~to_hash;

  // ---- FIFOs ----
  localparam int RETW = SW + RW;
  logic [RPW-1:0] ret_push_n;
  logic [(LANES+1)*RETW-1:0] ret_push;
  logic [RETW-1:0] ret_head;
  always_comb begin
    // Replies first, then the routed result, packed.
    for (int i = 0; i < LANES; i++)
      ret_push[i*RETW +: RETW] = (LW'(i) < wresp_n) ? {wresp_slot[i*SW +: SW], wresp_data[i*RW +: RW]}
                                                    : {last_slot, last_ref};
    ret_push[LANES*RETW +: RETW] = {last_slot, last_ref};
    ret_push_n = RPW'(wresp_n) + RPW'(to_ret);
  end
  ts_fifo #(.WIDTH(RETW), .DEPTH(SLOTS), .PUSHES(LANES + 1)) ret_fifo (
      .clk, .rst, .en, .push_n(ret_push_n), .push_data(ret_push), .pop(ret_valid & ret_ready),
      .head_valid(ret_valid), .head_data(ret_head), .count(ret_count));
  assign ret_slot = ret_head[RETW-1:RW];
  assign ret_ref = ret_head[RW-1:0];

  localparam int WALKW = SW + 64;
  logic [WALKW-1:0] walk_push;
  logic [WALKW-1:0] walk_head;
  assign walk_push = {last_slot, last_addr};
  ts_fifo #(.WIDTH(WALKW), .DEPTH(SLOTS), .PUSHES(1)) walk_fifo (
      .clk, .rst, .en, .push_n(to_walk), .push_data(walk_push), .pop(wr_valid & wr_ready),
      .head_valid(wr_valid), .head_data(walk_head), .count(walk_count));
  assign wr_slot = walk_head[WALKW-1:64];
  assign wr_addr = walk_head[63:0];

  localparam int HQW = SW + KW;
  logic [HQW-1:0] hq_push;
  logic [HQW-1:0] hq_head;
  assign hq_push = {last_slot, last_key};
  ts_fifo #(.WIDTH(HQW), .DEPTH(SLOTS), .PUSHES(1)) hq_fifo (
      .clk, .rst, .en, .push_n(to_hash), .push_data(hq_push), .pop(hq_valid & hq_ready),
      .head_valid(hq_valid), .head_data(hq_head), .count(hq_count));
  assign hq_slot = hq_head[HQW-1:KW];
  assign hq_key = hq_head[KW-1:0];

  // ---- Commands: the addressed slot's registers through bt_regs_next ----
  logic cmd_both;
  assign cmd_both = cmd_a[1];
  assign spill_valid = cmd_valid & (cmd_op == 3'd3) & cfg_stack & cmd_both & (sp_q[cmd_slot] >= cfg_onchip);
  assign spill_index = sp_q[cmd_slot][5:0];
  logic [TW-1:0] n_trail;
  logic [KW-1:0] n_key, n_pk, n_pad;
  logic          n_pv;
  logic [RW-1:0] n_pr, n_ur, n_gr;
  bt_regs_next #(.TW(TW), .KW(KW), .RW(RW)) u_next (
      .op(cmd_op), .a(cmd_a), .b(cmd_b), .r0(cmd_r0), .r1(cmd_r1), .trail(trail_q[cmd_slot]), .key(key_q[cmd_slot]),
      .pv(pv_q[cmd_slot]), .pk(pk_q[cmd_slot]), .pr(pr_q[cmd_slot]), .pad(pad_q[cmd_slot]), .ur(ur_q[cmd_slot]),
      .gr(gr_q[cmd_slot]), .trail_n(n_trail), .key_n(n_key), .pv_n(n_pv), .pk_n(n_pk), .pr_n(n_pr), .pad_n(n_pad),
      .ur_n(n_ur), .gr_n(n_gr));

  always_ff @(posedge clk) begin
    if (rst) begin
      for (int i = 0; i < LAT; i++) sv_q[i] <= 1'b0;
    end else begin
      if (en) begin
        sv_q[0] <= issue;
        ss_q[0] <= in_slot;
        ssrc_q[0] <= cfg_stack ? 3'd6 : {1'b0, c_src2};
        sn_q[0] <= c_n;
        sk_q[0] <= c_key_out;
        st_q[0] <= c_trail_out;
        sr_q[0] <= c_ref;
        se_q[0] <= c_empty;
        sp_spill_q[0] <= cfg_stack & pop_spilled;
        sa_q[0] <= pop_addr;
        for (int i = 1; i < LAT; i++) begin
          sv_q[i] <= sv_q[i-1];
          ss_q[i] <= ss_q[i-1];
          ssrc_q[i] <= ssrc_q[i-1];
          sn_q[i] <= sn_q[i-1];
          sk_q[i] <= sk_q[i-1];
          st_q[i] <= st_q[i-1];
          sr_q[i] <= sr_q[i-1];
          se_q[i] <= se_q[i-1];
          sp_spill_q[i] <= sp_spill_q[i-1];
          sa_q[i] <= sa_q[i-1];
        end
        // Write-back of the entering backtrack.
        if (issue) begin
          if (cfg_stack) begin
            sp_q[in_slot] <= pop_sp;
          end else begin
            trail_q[in_slot] <= c_trail_out;
            key_q[in_slot] <= c_key_out;
            if (c_post_hit) pv_q[in_slot] <= 1'b0;  // consumed, whichever way the target is found
          end
        end
      end
      if (cmd_valid) begin
        trail_q[cmd_slot] <= n_trail;
        key_q[cmd_slot] <= n_key;
        pv_q[cmd_slot] <= n_pv;
        pk_q[cmd_slot] <= n_pk;
        pr_q[cmd_slot] <= n_pr;
        pad_q[cmd_slot] <= n_pad;
        ur_q[cmd_slot] <= n_ur;
        gr_q[cmd_slot] <= n_gr;
        // The stack: a new ray's is empty; a descent that hit both pushes the
        // other child (on chip while there is room, else it is spilled).
        if (cmd_op == 3'd0) sp_q[cmd_slot] <= '0;
        if (cmd_op == 3'd3 && cfg_stack && cmd_both) begin
          if (sp_q[cmd_slot] < cfg_onchip) stk_q[cmd_slot][sp_q[cmd_slot][MW-1:0]] <= cmd_r0;
          sp_q[cmd_slot] <= sp_q[cmd_slot] + 7'd1;
        end
      end
    end
  end
endmodule
