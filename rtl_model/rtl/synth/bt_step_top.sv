// bt_step_top: the backtrack unit's datapath for synthesis (scripts/synth.sh,
// block "backtrack"): one backtrack step (bt_core) between the register
// holding a ray's trail, key, postponed key and padding key as the slot
// table hands them over and the register holding the result (distance, new
// trail and key, source). The registers of the rays themselves are storage
// (the slot table); one ray's with their update logic is block
// "backtrack_ray" (bt_ray).
module bt_step_top #(
    parameter int TW = 30,
    parameter int KW = 31,
    localparam int NW = $clog2(TW + 1)
) (
    input  logic          clk,
    input  logic          use_post,
    input  logic          use_uncle,
    input  logic          use_gu,
    input  logic [TW-1:0] trail,
    input  logic [KW-1:0] key,
    input  logic          post_valid,
    input  logic [KW-1:0] post_key,
    input  logic [KW-1:0] pad_key,
    output logic          empty,
    output logic [NW-1:0] n,
    output logic [TW-1:0] trail_out,
    output logic [KW-1:0] key_out,
    output logic [1:0]    src,
    output logic          post_hit
);
  logic [TW-1:0] trail_q;
  logic [KW-1:0] key_q, pk_q, pad_q;
  logic          pv_q;
  logic          c_empty, c_hit;
  logic [NW-1:0] c_n;
  logic [TW-1:0] c_trail;
  logic [KW-1:0] c_key;
  logic [1:0]    c_src;
  bt_core #(.TW(TW), .KW(KW)) u_core (
      .trail(trail_q), .key(key_q), .post_valid(pv_q), .post_key(pk_q), .pad_key(pad_q), .use_post, .use_uncle,
      .use_gu, .empty(c_empty), .n(c_n), .trail_out(c_trail), .key_out(c_key), .src(c_src), .post_hit(c_hit));
  always_ff @(posedge clk) begin
    trail_q <= trail;
    key_q <= key;
    pv_q <= post_valid;
    pk_q <= post_key;
    pad_q <= pad_key;
    empty <= c_empty;
    n <= c_n;
    trail_out <= c_trail;
    key_out <= c_key;
    src <= c_src;
    post_hit <= c_hit;
  end
endmodule
