// hash_plain_top: the plain scheme's lookup arithmetic (DESIGN.md block 2,
// Tarjan and Yao), for synthesis only (scripts/synth.sh, block
// "hash_lookup_plain"): bucket = k mod |D| and f = k mod |T| before the D
// read, two dividers of a key by a table size; slot = (f + D[bucket]) mod
// |T| after it. The RTL pipeline computes the chd scheme instead.
module hash_plain_top #(
    parameter int KW = 31
) (
    input  logic          clk,
    input  logic [31:0]   d_size,
    input  logic [31:0]   t_size,
    input  logic [KW-1:0] key,
    input  logic [31:0]   f_in,
    input  logic [31:0]   d_entry,
    output logic [31:0]   bucket,
    output logic [31:0]   f,
    output logic [31:0]   slot
);
  logic [KW-1:0] key_q;
  logic [31:0]   f_q, de_q, s;
  mod_add u_s (.a(f_q), .b(de_q), .t(t_size), .s(s));
  always_ff @(posedge clk) begin
    key_q <= key;
    f_q <= f_in;
    de_q <= d_entry;
    bucket <= 32'(64'(key_q) % 64'(d_size));
    f <= 32'(64'(key_q) % 64'(t_size));
    slot <= s;
  end
endmodule
