// mod_add: a + b modulo t for a, b < t: one addition and one conditional
// subtraction (the subtraction computed beside the sum, the borrow selects).
module mod_add (
    input  logic [31:0] a,
    input  logic [31:0] b,
    input  logic [31:0] t,
    output logic [31:0] s
);
  logic [32:0] sum;
  /* verilator lint_off UNUSEDSIGNAL */
  logic [33:0] diff;  // bit 32 is never read: a borrow reaches bit 33
  /* verilator lint_on UNUSEDSIGNAL */
  assign sum = {1'b0, a} + {1'b0, b};
  assign diff = {1'b0, sum} - {2'b0, t};
  assign s = diff[33] ? sum[31:0] : diff[31:0];
endmodule

