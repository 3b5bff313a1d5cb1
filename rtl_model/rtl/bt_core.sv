// bt_core: one backtrack step of the bit-trail methods, combinational
// (DESIGN.md "Traversal methods"): n = ctz(trail), trail' = (trail >> n) ^ 1,
// key' = (key >> n) ^ 1, then where the target is found, in the unit's
// priority order: the postponed-node register, the uncle link, the
// grand-uncle link (both in the padding of the last fetched inner node, key
// pad_key), else the hash map. The C++ reference is
// FunctionalCheck::backtrack_or_end (rtl_model/check/functional_check.cpp).
//
// Logic depth: ctz is a tree of log2(TW) levels of (OR, 2:1 select); the
// shifts are log2(TW) levels of 2:1 selects; each compare is an XOR and an
// AND tree of log2(KW) levels; the select of the source is two levels. The
// longest path is trail -> ctz -> key shift -> compare with the postponed
// key -> source.
//
// Contract: trail != 0 (a backtrack only starts on a non-empty trail;
// `empty` says when it is not, and the other outputs are then don't-care).
module bt_core #(
    parameter int TW = 30,  // trail bits (the tree depth)
    parameter int KW = 31,  // key bits (the tree depth + 1, at most 64)
    localparam int NW = $clog2(TW + 1)
) (
    input  logic [TW-1:0] trail,
    input  logic [KW-1:0] key,
    input  logic          post_valid,
    input  logic [KW-1:0] post_key,
    input  logic [KW-1:0] pad_key,
    input  logic          use_post,
    input  logic          use_uncle,
    input  logic          use_gu,
    output logic          empty,
    output logic [NW-1:0] n,
    output logic [TW-1:0] trail_out,
    output logic [KW-1:0] key_out,
    output logic [1:0]    src,       // Source: 0 postponed, 1 uncle, 2 grand uncle, 3 hash lookup
    output logic          post_hit   // the postponed register holds key': it is consumed
);
  // ctz as a tree over P = 2^L >= TW leaves. Leaf i is "set" when trail[i]
  // is; leaves past TW are set, so an empty trail counts TW or more.
  localparam int L = (TW <= 1) ? 1 : $clog2(TW);
  localparam int P = 1 << L;

  // Level l has P >> l nodes; node j covers bits [j*2^l, (j+1)*2^l).
  // any[l][j]: a bit of the range is set; cnt[l][j]: its trailing zeros
  // (l bits, valid when any).
  logic [P-1:0] any_l[L+1];
  logic [L-1:0] cnt_l[L+1][P];

  always_comb begin
    for (int i = 0; i < P; i++) begin
      any_l[0][i] = (i < TW) ? trail[i] : 1'b1;
      cnt_l[0][i] = '0;
    end
    for (int l = 1; l <= L; l++) begin
      for (int j = 0; j < P; j++) begin
        any_l[l][j] = 1'b0;
        cnt_l[l][j] = '0;
      end
      for (int j = 0; j < (P >> l); j++) begin
        any_l[l][j] = any_l[l-1][2*j] | any_l[l-1][2*j+1];
        // Low half set: its count; else 2^(l-1) plus the high half's.
        cnt_l[l][j] = any_l[l-1][2*j] ? cnt_l[l-1][2*j] : (cnt_l[l-1][2*j+1] | (L'(1) << (l - 1)));
      end
    end
  end

  logic [L-1:0] ctz;
  assign ctz = cnt_l[L][0];
  assign empty = ~|trail;

  // n in NW bits; with an empty trail it is don't-care.
  always_comb begin
    n = '0;
    n[((L < NW) ? L : NW)-1:0] = ctz[((L < NW) ? L : NW)-1:0];
  end

  // Barrel shifts right by ctz, then flip bit 0.
  logic [TW-1:0] trail_sh;
  logic [KW-1:0] key_sh;
  assign trail_sh = trail >> ctz;
  assign key_sh = key >> ctz;
  assign trail_out = trail_sh ^ TW'(1);
  assign key_out = key_sh ^ KW'(1);

  // The compares against the registers, and the priority order.
  logic uncle_hit, gu_hit;
  assign post_hit = post_valid & (post_key == key_out);
  assign uncle_hit = key_out == (pad_key ^ KW'(1));
  assign gu_hit = key_out == ((pad_key >> 1) ^ KW'(1));
  always_comb begin
    if (use_post & post_hit) src = 2'd0;
    else if (use_uncle & uncle_hit) src = 2'd1;
    else if (use_gu & gu_hit) src = 2'd2;
    else src = 2'd3;
  end
endmodule
