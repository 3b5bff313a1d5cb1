// bt_ray: the backtrack unit for one ray slot, as synthesized for area and
// timing (scripts/synth.sh, block "backtrack"): the trail and key registers,
// the postponed-node register (valid, key, reference), the key of the last
// fetched inner node and its uncle and grand-uncle references, their updates
// (bt_regs_next), and one backtrack step (bt_core) whose result is
// registered and written back. bt_unit holds the same registers per slot in
// a register file and computes with the same two modules.
module bt_ray #(
    parameter int TW = 30,
    parameter int KW = 31,
    parameter int RW = 32,
    localparam int NW = $clog2(TW + 1)
) (
    input  logic          clk,
    input  logic          use_post,
    input  logic          use_uncle,
    input  logic          use_gu,
    input  logic          cmd_valid,
    input  logic [2:0]    cmd_op,
    input  logic [63:0]   cmd_a,
    input  logic [63:0]   cmd_b,
    input  logic [RW-1:0] cmd_r0,
    input  logic [RW-1:0] cmd_r1,
    input  logic          go,        // backtrack in this cycle
    output logic          done,      // the trail was empty
    output logic [NW-1:0] n,
    output logic [1:0]    src,
    output logic [KW-1:0] key_out,   // the target's key (for the hash lookup)
    output logic [RW-1:0] ref_out    // the target, when a register or link holds it
);
  logic [TW-1:0] trail_q;
  logic [KW-1:0] key_q, pk_q, pad_q;
  logic          pv_q;
  logic [RW-1:0] pr_q, ur_q, gr_q;

  logic [TW-1:0] trail_n;
  logic [KW-1:0] key_n, pk_n, pad_n;
  logic          pv_n;
  logic [RW-1:0] pr_n, ur_n, gr_n;
  bt_regs_next #(.TW(TW), .KW(KW), .RW(RW)) u_next (
      .op(cmd_op), .a(cmd_a), .b(cmd_b), .r0(cmd_r0), .r1(cmd_r1), .trail(trail_q), .key(key_q), .pv(pv_q),
      .pk(pk_q), .pr(pr_q), .pad(pad_q), .ur(ur_q), .gr(gr_q), .trail_n, .key_n, .pv_n, .pk_n, .pr_n, .pad_n, .ur_n,
      .gr_n);

  logic          c_empty, c_hit;
  logic [NW-1:0] c_n;
  logic [TW-1:0] c_trail;
  logic [KW-1:0] c_key;
  logic [1:0]    c_src;
  bt_core #(.TW(TW), .KW(KW)) u_core (
      .trail(trail_q), .key(key_q), .post_valid(pv_q), .post_key(pk_q), .pad_key(pad_q), .use_post, .use_uncle,
      .use_gu, .empty(c_empty), .n(c_n), .trail_out(c_trail), .key_out(c_key), .src(c_src), .post_hit(c_hit));

  always_ff @(posedge clk) begin
    if (go) begin
      trail_q <= c_trail;
      key_q <= c_key;
      if (c_hit) pv_q <= 1'b0;
      done <= c_empty;
      n <= c_n;
      src <= c_src;
      key_out <= c_key;
      case (c_src)
        2'd0: ref_out <= pr_q;
        2'd1: ref_out <= ur_q;
        2'd2: ref_out <= gr_q;
        default: ref_out <= '0;
      endcase
    end else if (cmd_valid) begin
      trail_q <= trail_n;
      key_q <= key_n;
      pv_q <= pv_n;
      pk_q <= pk_n;
      pr_q <= pr_n;
      pad_q <= pad_n;
      ur_q <= ur_n;
      gr_q <= gr_n;
    end
  end
endmodule
