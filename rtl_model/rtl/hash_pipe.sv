// hash_pipe: the arithmetic of the Chd hash lookup (sim/core/hash_view.h)
// before the D read, in four pipeline stages.
//
//   stage 1: v = (key ^ seed) ^ (... >> 30), times mix64's first constant;
//            beside it h = (a key + c) mod 2^64 >> 32 (multiply-add-shift,
//            Dietzfelbinger 1996);
//   stage 2: mix64's second xor-shift and multiply, and its last xor-shift:
//            x; beside it g = 1 + (h (|T|-1) >> 32);
//   stage 3: bucket = x_hi |D| >> 32, f = x_lo |T| >> 32 (multiply-high
//            range reduction, Lemire 2019); beside them 2g and 3g modulo |T|;
//   stage 4: c1 = f + g, c2 = f + 2g, c3 = f + 3g modulo |T| (mod_add), and
//            D's byte address.
//   c_d0 = (f + d0 g) mod |T| for the four d0 a D entry can hold; after the
//   D read only hash_slot_calc remains. There is no divider anywhere, and no
//   stage has more than one multiply in series.
//
// A lookup that enters in cycle c is computed in cycles c .. c + 3 and done
// (out_valid, from stage 4's register) in cycle c + LAT; with LAT above 4 its
// result waits LAT - 4 more cycles in registers. LAT below 4 is not built.
module hash_pipe #(
    parameter int KW = 64,   // key bits
    parameter int SW = 8,    // slot-id bits (carried along)
    parameter int LAT = 4    // hash.latency, at least 4
) (
    input  logic          clk,
    input  logic          rst,
    input  logic          en,
    input  logic [63:0]   cfg_seed,
    input  logic [63:0]   cfg_a,         // g's multiplier (odd)
    input  logic [63:0]   cfg_c,         // g's addend
    input  logic [31:0]   cfg_d_size,
    input  logic [31:0]   cfg_t_size,
    input  logic [31:0]   cfg_t_m1,      // |T| - 1
    input  logic [63:0]   cfg_d_base,
    input  logic [3:0]    cfg_d_bytes,
    input  logic          in_valid,      // enters in this cycle (`en` high)
    input  logic [SW-1:0] in_slot,
    input  logic [KW-1:0] in_key,
    output logic          out_valid,
    output logic [SW-1:0] out_slot,
    output logic [31:0]   out_bucket,
    output logic [63:0]   out_d_addr,
    output logic [127:0]  out_c,         // c_d0 in bits [32 d0 +: 32]
    output logic          busy           // a lookup is in the stages
);
  // Stage 1.
  logic [63:0] v0, v1, m1;
  /* verilator lint_off UNUSEDSIGNAL */
  logic [63:0] hp;  // its high half is h
  /* verilator lint_on UNUSEDSIGNAL */
  assign v0 = 64'(in_key) ^ cfg_seed;
  assign v1 = v0 ^ (v0 >> 30);
  assign m1 = v1 * 64'hbf58476d1ce4e5b9;
  assign hp = cfg_a * 64'(in_key) + cfg_c;
  logic          v_1;
  logic [SW-1:0] s1;
  logic [63:0]   m1q;
  logic [31:0]   h1q;

  // Stage 2.
  logic [63:0] v2, m2, x2;
  /* verilator lint_off UNUSEDSIGNAL */
  logic [63:0] mg;  // its high half is the result
  /* verilator lint_on UNUSEDSIGNAL */
  logic [31:0] g2;
  assign v2 = m1q ^ (m1q >> 27);
  assign m2 = v2 * 64'h94d049bb133111eb;
  assign x2 = m2 ^ (m2 >> 31);
  assign mg = 64'(h1q) * 64'(cfg_t_m1);
  assign g2 = (cfg_t_size > 32'd1) ? mg[63:32] + 32'd1 : 32'd0;
  logic          v_2;
  logic [SW-1:0] s2;
  logic [63:0]   x2q;
  logic [31:0]   g2q;

  // Stage 3.
  /* verilator lint_off UNUSEDSIGNAL */
  logic [63:0] mb, mf;  // the high halves are the results
  /* verilator lint_on UNUSEDSIGNAL */
  logic [31:0] gg_3, ggg_3;
  assign mb = 64'(x2q[63:32]) * 64'(cfg_d_size);
  assign mf = 64'(x2q[31:0]) * 64'(cfg_t_size);
  mod_add u_gg (.a(g2q), .b(g2q), .t(cfg_t_size), .s(gg_3));
  mod_add u_ggg (.a(gg_3), .b(g2q), .t(cfg_t_size), .s(ggg_3));
  logic          v3;
  logic [SW-1:0] s3;
  logic [31:0]   b3q, f3q, g3q, gg_3q, ggg_3q;

  // Stage 4.
  logic [31:0] c1_4, c2_4, c3_4;
  mod_add u_c1 (.a(f3q), .b(g3q), .t(cfg_t_size), .s(c1_4));
  mod_add u_c2 (.a(f3q), .b(gg_3q), .t(cfg_t_size), .s(c2_4));
  mod_add u_c3 (.a(f3q), .b(ggg_3q), .t(cfg_t_size), .s(c3_4));
  // The stage's result as one word: valid, slot, bucket, D address, c3..c0.
  localparam int RW4 = 1 + SW + 32 + 64 + 128;
  logic [RW4-1:0] r4;
  assign r4 = {v3, s3, b3q, cfg_d_base + 64'(b3q) * 64'(cfg_d_bytes), c3_4, c2_4, c1_4, f3q};

  // Stage 4's register, and LAT - 4 more of delay after it.
  localparam int TAIL = LAT - 3;
  logic [RW4-1:0] r_q[TAIL];
  logic [RW4-1:0] done;
  assign done = r_q[TAIL-1];

  always_ff @(posedge clk) begin
    if (rst) begin
      v_1 <= 1'b0;
      v_2 <= 1'b0;
      v3 <= 1'b0;
      for (int i = 0; i < TAIL; i++) r_q[i] <= '0;
    end else if (en) begin
      v_1 <= in_valid;
      s1 <= in_slot;
      m1q <= m1;
      h1q <= hp[63:32];
      v_2 <= v_1;
      s2 <= s1;
      x2q <= x2;
      g2q <= g2;
      v3 <= v_2;
      s3 <= s2;
      b3q <= mb[63:32];
      f3q <= mf[63:32];
      g3q <= g2q;
      gg_3q <= gg_3;
      ggg_3q <= ggg_3;
      r_q[0] <= r4;
      for (int i = 1; i < TAIL; i++) r_q[i] <= r_q[i-1];
    end
  end

  assign out_valid = done[RW4-1];
  assign out_slot = done[RW4-2 -: SW];
  assign out_bucket = done[RW4-2-SW -: 32];
  assign out_d_addr = done[191:128];
  assign out_c = done[127:0];
  logic tail_any;
  always_comb begin
    tail_any = 1'b0;
    for (int i = 0; i < TAIL; i++) tail_any = tail_any | r_q[i][RW4-1];
  end
  assign busy = v_1 | v_2 | v3 | tail_any;
endmodule
