// The plain scheme's lookup arithmetic (DESIGN.md block 2, Tarjan and Yao),
// for synthesis only (scripts/synth.sh). hash_plain_top, block
// "hash_lookup_plain": before the D read, bucket = k mod |D| and
// f = k mod |T|: two dividers of a key by a table size. hash_plain_slot_top,
// block "hash_slot_plain": after it, (f + D[bucket]) mod |T| (mod_add). The
// RTL pipeline computes the chd scheme instead.
module hash_plain_top #(
    parameter int KW = 31
) (
    input  logic          clk,
    input  logic [31:0]   d_size,
    input  logic [31:0]   t_size,
    input  logic [KW-1:0] key,
    output logic [31:0]   bucket,
    output logic [31:0]   f
);
  logic [KW-1:0] key_q;
  always_ff @(posedge clk) begin
    key_q <= key;
    bucket <= 32'(64'(key_q) % 64'(d_size));
    f <= 32'(64'(key_q) % 64'(t_size));
  end
endmodule

module hash_plain_slot_top (
    input  logic        clk,
    input  logic [31:0] t_size,
    input  logic [31:0] f_in,
    input  logic [31:0] d_entry,
    output logic [31:0] slot
);
  logic [31:0] f_q, de_q, s;
  mod_add u_s (.a(f_q), .b(de_q), .t(t_size), .s(s));
  always_ff @(posedge clk) begin
    f_q <= f_in;
    de_q <= d_entry;
    slot <= s;
  end
endmodule
