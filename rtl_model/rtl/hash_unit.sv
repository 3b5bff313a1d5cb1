// hash_unit: the hash lookup pipeline of the traversal unit, as the cycle
// model (rtl_model/hash/impl/hash_lookup.cpp) times it: key in, the hashing
// arithmetic in LAT stages (hash_pipe), the D address, the D read, the T
// address (hash_slot_calc), the T read, the node reference out.
//
// Reads go through request/response ports: a request is valid with its
// address and taken in the cycle the memory system takes it (`*_ready`), or
// refused and offered again; one reply per table comes back a cycle, in the
// order the memory system returns them (replies it has ready beyond that
// wait on its side: the unit issues one T read a cycle and sends one node a
// cycle on, so a reply that waits there is not later for it). A D reply
// carries the entry, a T reply the node reference.
//
// One lookup may enter every cfg_interval cycles. In a cycle: T replies
// enter the done FIFO, D replies the T FIFO, a finished hashing the D FIFO;
// then the T FIFO's head offers its read, the D FIFO's head its read, the
// done FIFO's head leaves, and a lookup may enter: all with fall-through, as
// in the C++ unit. Everything advances only in cycles with `en` high.
module hash_unit #(
    parameter int KW = 64,
    parameter int SLOTS = 256,
    parameter int LAT = 4,     // hash.latency (at least 4: the stages of hash_pipe)
    localparam int SW = (SLOTS <= 1) ? 1 : $clog2(SLOTS),
    localparam int CW = $clog2(SLOTS + 1)
) (
    input  logic          clk,
    input  logic          rst,
    input  logic          en,
    // Configuration, constant during a run (the table's size and seed).
    input  logic [63:0]   cfg_seed,
    input  logic [63:0]   cfg_a,
    input  logic [63:0]   cfg_c,
    input  logic [31:0]   cfg_d_size,
    input  logic [31:0]   cfg_t_size,
    input  logic [31:0]   cfg_t_m1,
    input  logic [4:0]    cfg_d1_bits,
    input  logic [63:0]   cfg_d_base,
    input  logic [3:0]    cfg_d_bytes,
    input  logic [63:0]   cfg_t_base,
    input  logic [19:0]   cfg_interval,  // hash.issue_interval
    // A key to look up.
    input  logic          in_valid,
    input  logic [SW-1:0] in_slot,
    input  logic [KW-1:0] in_key,
    output logic          in_ready,
    // D reads.
    output logic          dr_valid,
    output logic [SW-1:0] dr_slot,
    output logic [31:0]   dr_index,
    output logic [63:0]   dr_addr,
    input  logic          dr_ready,
    input  logic          dresp_valid,
    input  logic [SW-1:0] dresp_slot,
    input  logic [31:0]   dresp_data,
    // T reads.
    output logic          tr_valid,
    output logic [SW-1:0] tr_slot,
    output logic [31:0]   tr_index,
    output logic [63:0]   tr_addr,
    input  logic          tr_ready,
    input  logic          tresp_valid,
    input  logic [SW-1:0] tresp_slot,
    input  logic [31:0]   tresp_data,
    // The node found.
    output logic          out_valid,
    output logic [SW-1:0] out_slot,
    output logic [31:0]   out_ref,
    input  logic          out_ready,
    // State held (before this cycle's edge), for the accounting.
    output logic          arith_busy,
    output logic [CW-1:0] d_count,
    output logic [CW-1:0] t_count,
    output logic [CW-1:0] done_count
);
  // ---- Issue interval ----
  logic [19:0] wait_q;
  assign in_ready = wait_q == '0;

  // ---- Hashing ----
  logic          a_valid;
  logic [SW-1:0] a_slot;
  logic [31:0]   a_bucket;
  logic [63:0]   a_daddr;
  logic [127:0]  a_c;
  logic          pipe_busy;
  hash_pipe #(.KW(KW), .SW(SW), .LAT(LAT)) arith (
      .clk, .rst, .en, .cfg_seed, .cfg_a, .cfg_c, .cfg_d_size, .cfg_t_size, .cfg_t_m1, .cfg_d_base, .cfg_d_bytes,
      .in_valid(in_valid & in_ready), .in_slot, .in_key, .out_valid(a_valid), .out_slot(a_slot),
      .out_bucket(a_bucket), .out_d_addr(a_daddr), .out_c(a_c), .busy(pipe_busy));
  assign arith_busy = pipe_busy;

  // Each lookup's candidates, by slot, from the end of its hashing to its T read.
  logic [127:0] cand_q[SLOTS];

  // ---- D FIFO: hashed, waiting to read D ----
  localparam int DW = SW + 32 + 64;
  logic [DW-1:0] d_push;
  logic [DW-1:0] d_head;
  assign d_push = {a_slot, a_bucket, a_daddr};
  ts_fifo #(.WIDTH(DW), .DEPTH(SLOTS), .PUSHES(1)) d_fifo (
      .clk, .rst, .en, .push_n(a_valid), .push_data(d_push), .pop(dr_valid & dr_ready), .head_valid(dr_valid),
      .head_data(d_head), .count(d_count));
  assign dr_slot = d_head[DW-1:96];
  assign dr_index = d_head[95:64];
  assign dr_addr = d_head[63:0];

  // ---- T FIFO: D entry back, waiting to read T ----
  localparam int TWD = SW + 32;
  logic [TWD-1:0] t_push;
  logic [TWD-1:0] t_head;
  assign t_push = {dresp_slot, dresp_data};
  ts_fifo #(.WIDTH(TWD), .DEPTH(SLOTS), .PUSHES(1)) t_fifo (
      .clk, .rst, .en, .push_n(dresp_valid), .push_data(t_push), .pop(tr_valid & tr_ready), .head_valid(tr_valid),
      .head_data(t_head), .count(t_count));
  assign tr_slot = t_head[TWD-1:32];
  logic [31:0] t_slot_idx;
  logic [127:0] head_c;
  assign head_c = cand_q[tr_slot];
  hash_slot_calc u_slot (.c(head_c), .d_entry(t_head[31:0]), .d1_bits(cfg_d1_bits), .t_size(cfg_t_size),
                         .slot(t_slot_idx));
  assign tr_index = t_slot_idx;
  assign tr_addr = cfg_t_base + {30'b0, t_slot_idx, 2'b00};

  // ---- Done FIFO: T entry back, waiting for the dispatcher ----
  localparam int OW = SW + 32;
  logic [OW-1:0] o_push;
  logic [OW-1:0] o_head;
  assign o_push = {tresp_slot, tresp_data};
  ts_fifo #(.WIDTH(OW), .DEPTH(SLOTS), .PUSHES(1)) o_fifo (
      .clk, .rst, .en, .push_n(tresp_valid), .push_data(o_push), .pop(out_valid & out_ready), .head_valid(out_valid),
      .head_data(o_head), .count(done_count));
  assign out_slot = o_head[OW-1:32];
  assign out_ref = o_head[31:0];

  always_ff @(posedge clk) begin
    if (rst) begin
      wait_q <= '0;
    end else if (en) begin
      if (in_valid & in_ready) wait_q <= cfg_interval - 20'd1;
      else if (wait_q != '0) wait_q <= wait_q - 20'd1;
      if (a_valid) cand_q[a_slot] <= a_c;
    end
  end
endmodule
