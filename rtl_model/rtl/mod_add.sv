// mod_add: a + b modulo t for a, b < t: the sum and the sum less t side by
// side (one carry-save step and one addition for the second), and the
// borrow of the second picks.
module mod_add (
    input  logic [31:0] a,
    input  logic [31:0] b,
    input  logic [31:0] t,
    output logic [31:0] s
);
  logic [31:0] sum;  // used only when below t
  /* verilator lint_off UNUSEDSIGNAL */
  logic [33:0] diff;  // bit 32 is never read: a borrow reaches bit 33
  /* verilator lint_on UNUSEDSIGNAL */
  assign sum = a + b;
  assign diff = {2'b0, a} + {2'b0, b} - {2'b0, t};
  assign s = diff[33] ? sum : diff[31:0];
endmodule
