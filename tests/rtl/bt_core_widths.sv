// bt_core at every trail width from 1 to 64 side by side, for
// tests/test_rtl_verilog.cpp: instance w of group a has TW = KW = w, of
// group b TW = w and KW = min(w + 1, 64) (a key one bit wider than the
// trail, as the unit sizes them). Each takes the low bits of the shared
// inputs; its outputs sit in 64-bit (n: 8-bit, src: 2-bit) fields, field w-1.
module bt_core_widths (
    input  logic [63:0]     trail,
    input  logic [63:0]     key,
    input  logic [63:0]     post_key,
    input  logic [63:0]     pad_key,
    input  logic            post_valid,
    input  logic            use_post,
    input  logic            use_uncle,
    input  logic            use_gu,
    output logic [64*64-1:0] a_trail,
    output logic [64*64-1:0] a_key,
    output logic [64*8-1:0]  a_n,
    output logic [64*2-1:0]  a_src,
    output logic [63:0]      a_empty,
    output logic [63:0]      a_post_hit,
    output logic [64*64-1:0] b_trail,
    output logic [64*64-1:0] b_key,
    output logic [64*8-1:0]  b_n,
    output logic [64*2-1:0]  b_src,
    output logic [63:0]      b_empty,
    output logic [63:0]      b_post_hit
);
  for (genvar w = 1; w <= 64; w++) begin : g
    localparam int KB = (w < 64) ? w + 1 : 64;
    localparam int NW = $clog2(w + 1);
    logic [w-1:0]  at;
    logic [w-1:0]  ak;
    logic [NW-1:0] an;
    logic [w-1:0]  bt;
    logic [KB-1:0] bk;
    logic [NW-1:0] bn;
    bt_core #(.TW(w), .KW(w)) ua (
        .trail(trail[w-1:0]), .key(key[w-1:0]), .post_valid, .post_key(post_key[w-1:0]),
        .pad_key(pad_key[w-1:0]), .use_post, .use_uncle, .use_gu, .empty(a_empty[w-1]), .n(an),
        .trail_out(at), .key_out(ak), .src(a_src[2*(w-1) +: 2]), .post_hit(a_post_hit[w-1]));
    bt_core #(.TW(w), .KW(KB)) ub (
        .trail(trail[w-1:0]), .key(key[KB-1:0]), .post_valid, .post_key(post_key[KB-1:0]),
        .pad_key(pad_key[KB-1:0]), .use_post, .use_uncle, .use_gu, .empty(b_empty[w-1]), .n(bn),
        .trail_out(bt), .key_out(bk), .src(b_src[2*(w-1) +: 2]), .post_hit(b_post_hit[w-1]));
    assign a_trail[64*(w-1) +: 64] = 64'(at);
    assign a_key[64*(w-1) +: 64] = 64'(ak);
    assign a_n[8*(w-1) +: 8] = 8'(an);
    assign b_trail[64*(w-1) +: 64] = 64'(bt);
    assign b_key[64*(w-1) +: 64] = 64'(bk);
    assign b_n[8*(w-1) +: 8] = 8'(bn);
  end
endmodule
