// hash_slot_calc: the step between the D and T reads of a Chd lookup
// (sim/core/hash_view.h, hash_slot).
// The T index from a lookup's candidates and its D entry (d0 in the two
// bits above d1's d1_bits): c_d0 + d1 modulo |T|. Contract: d1 < |T| (the
// builder's d1 search), so one conditional subtraction is enough.
module hash_slot_calc (
    input  logic [127:0] c,  // candidate d0 in bits [32 d0 +: 32]
    input  logic [31:0] d_entry,
    input  logic [4:0]  d1_bits,
    input  logic [31:0] t_size,
    output logic [31:0] slot
);
  logic [1:0]  d0;
  logic [31:0] d1, base;
  assign d0 = 2'(d_entry >> d1_bits);
  assign d1 = d_entry & ~(32'hffffffff << d1_bits);
  always_comb
    case (d0)
      2'd0: base = c[31:0];
      2'd1: base = c[63:32];
      2'd2: base = c[95:64];
      default: base = c[127:96];
    endcase
  mod_add u_s (.a(base), .b(d1), .t(t_size), .s(slot));
endmodule
