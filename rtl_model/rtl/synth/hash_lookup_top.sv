// Synthesis tops of the chd lookup's two halves (scripts/synth.sh):
// hash_lookup_top, block "hash_lookup": hash_pipe's four stages before the
// D read (its longest path is its deepest stage); hash_slot_top, block
// "hash_slot": the step after the D read (hash_slot_calc and T's byte
// address) between a register holding the D entry with the lookup's
// candidates and a register holding the address: what has to fit in the
// cycle the D reply comes back in, as the model has no cycle between the D
// and the T read. The per-slot storage and FIFOs of the whole unit are in
// block "hash_unit".
module hash_lookup_top #(
    parameter int KW = 31
) (
    input  logic          clk,
    input  logic          rst,
    input  logic [63:0]   cfg_seed,
    input  logic [63:0]   cfg_a,
    input  logic [63:0]   cfg_c,
    input  logic [31:0]   cfg_d_size,
    input  logic [31:0]   cfg_t_size,
    input  logic [31:0]   cfg_t_m1,
    input  logic [63:0]   cfg_d_base,
    input  logic [3:0]    cfg_d_bytes,
    input  logic          in_valid,
    input  logic [KW-1:0] in_key,
    output logic          d_valid,
    output logic [63:0]   d_addr,
    output logic [127:0]  d_cand
);
  /* verilator lint_off UNUSEDSIGNAL */
  logic [4:0]  unused_slot;
  logic [31:0] unused_bucket;
  logic        unused_busy;
  /* verilator lint_on UNUSEDSIGNAL */
  hash_pipe #(.KW(KW), .SW(5), .LAT(4)) u_pipe (
      .clk, .rst, .en(1'b1), .cfg_seed, .cfg_a, .cfg_c, .cfg_d_size, .cfg_t_size, .cfg_t_m1, .cfg_d_base,
      .cfg_d_bytes, .in_valid, .in_slot(5'd0), .in_key, .out_valid(d_valid), .out_slot(unused_slot),
      .out_bucket(unused_bucket), .out_d_addr(d_addr), .out_c(d_cand), .busy(unused_busy));
endmodule

module hash_slot_top (
    input  logic          clk,
    input  logic [31:0]   cfg_t_size,
    input  logic [4:0]    cfg_d1_bits,
    input  logic [63:0]   cfg_t_base,
    input  logic [127:0]  resp_cand,     // the candidates of the lookup whose D entry is back
    input  logic [31:0]   resp_d_entry,
    output logic [63:0]   t_addr
);
  logic [127:0] cand_q;
  logic [31:0]  entry_q, slot;
  hash_slot_calc u_slot (.c(cand_q), .d_entry(entry_q), .d1_bits(cfg_d1_bits), .t_size(cfg_t_size), .slot(slot));
  always_ff @(posedge clk) begin
    cand_q <= resp_cand;
    entry_q <= resp_d_entry;
    t_addr <= cfg_t_base + {30'b0, slot, 2'b00};
  end
endmodule
