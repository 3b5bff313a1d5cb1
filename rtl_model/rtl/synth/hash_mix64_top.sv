// The chd lookup's arithmetic as it was before issue 18, for synthesis only
// (scripts/synth.sh), to show what it would cost. hash_mix64_top, block
// "hash_lookup_mix64": before the D read, x = mix64(key ^ seed),
// bucket = x_hi |D| >> 32, f = x_lo |T| >> 32, g = 1 + (mix64(x)_lo (|T|-1)
// >> 32): four 64 x 64 multiplies in series, then one 32 x 32.
// hash_mod_slot_top, block "hash_slot_mix64": after it,
// (f + d0 g + d1) mod |T| with d0 < 256: a multiply and a divider in the
// cycle between the D and the T read. Each between registers.
module hash_mix64_top #(
    parameter int KW = 31
) (
    input  logic          clk,
    input  logic [63:0]   seed,
    input  logic [31:0]   d_size,
    input  logic [31:0]   t_size,
    input  logic [KW-1:0] key,
    output logic [31:0]   bucket,
    output logic [31:0]   f,
    output logic [31:0]   g
);
  function automatic logic [63:0] mix64(input logic [63:0] v);
    logic [63:0] x;
    x = v ^ (v >> 30);
    x = x * 64'hbf58476d1ce4e5b9;
    x = x ^ (x >> 27);
    x = x * 64'h94d049bb133111eb;
    mix64 = x ^ (x >> 31);
  endfunction
  logic [KW-1:0] key_q;
  logic [63:0]   x;
  /* verilator lint_off UNUSEDSIGNAL */
  logic [63:0]   y, mb, mf, mg;  // halves of products
  /* verilator lint_on UNUSEDSIGNAL */
  logic [31:0]   t_m1;
  assign t_m1 = t_size - 32'd1;
  assign x = mix64(64'(key_q) ^ seed);
  assign y = mix64(x);
  assign mb = 64'(x[63:32]) * 64'(d_size);
  assign mf = 64'(x[31:0]) * 64'(t_size);
  assign mg = 64'(y[31:0]) * 64'(t_m1);
  always_ff @(posedge clk) begin
    key_q <= key;
    bucket <= mb[63:32];
    f <= mf[63:32];
    g <= (t_size > 32'd1) ? mg[63:32] + 32'd1 : 32'd0;
  end
endmodule

module hash_mod_slot_top (
    input  logic        clk,
    input  logic [31:0] t_size,
    input  logic [4:0]  d1_bits,
    input  logic [31:0] d_entry,
    input  logic [31:0] f_in,
    input  logic [31:0] g_in,
    output logic [31:0] slot
);
  logic [31:0] de_q, f_q, g_q;
  logic [7:0]  d0;
  logic [31:0] d1;
  logic [63:0] sum;
  assign d0 = 8'(de_q >> d1_bits);
  assign d1 = de_q & ~(32'hffffffff << d1_bits);
  assign sum = 64'(f_q) + 64'(d0) * 64'(g_q) + 64'(d1);
  always_ff @(posedge clk) begin
    de_q <= d_entry;
    f_q <= f_in;
    g_q <= g_in;
    slot <= 32'(sum % 64'(t_size));
  end
endmodule
