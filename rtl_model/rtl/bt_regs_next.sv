// bt_regs_next: what a ray's backtrack registers become when another unit
// reports what the ray did (combinational; the register file of bt_unit and
// the one-ray block bt_ray both write it back). The C++ reference is
// FunctionalCheck (rtl_model/check/functional_check.cpp): begin, visit
// (NodeFetch) and next (Descend, TMaskCull).
//
//   op 0, a ray starts: key 1 (the root), empty trail, nothing postponed;
//   op 1, a resumed ray: key a and trail b, as it paused;
//   op 2, an inner node is fetched: its key becomes the padding key and r0,
//         r1 its uncle and grand-uncle references;
//   op 3, a descent (a bit 0: the child, bit 1: both children were hit):
//         key = key << 1 | child, trail = trail << 1 | both; both hit: the
//         other child (key ^ 1, reference r0) goes in the postponed-node register;
//   op 4, a t-interval cull: trail &= ~a.
module bt_regs_next #(
    parameter int TW = 30,
    parameter int KW = 31,
    parameter int RW = 32
) (
    input  logic [2:0]    op,
    /* verilator lint_off UNUSEDSIGNAL */
    input  logic [63:0]   a,  // 64-bit command words; a narrower unit uses their low bits
    input  logic [63:0]   b,
    /* verilator lint_on UNUSEDSIGNAL */
    input  logic [RW-1:0] r0,
    input  logic [RW-1:0] r1,
    input  logic [TW-1:0] trail,
    input  logic [KW-1:0] key,
    input  logic          pv,
    input  logic [KW-1:0] pk,
    input  logic [RW-1:0] pr,
    input  logic [KW-1:0] pad,
    input  logic [RW-1:0] ur,
    input  logic [RW-1:0] gr,
    output logic [TW-1:0] trail_n,
    output logic [KW-1:0] key_n,
    output logic          pv_n,
    output logic [KW-1:0] pk_n,
    output logic [RW-1:0] pr_n,
    output logic [KW-1:0] pad_n,
    output logic [RW-1:0] ur_n,
    output logic [RW-1:0] gr_n
);
  logic child, both;
  logic [KW-1:0] key_down;
  assign child = a[0];
  assign both = a[1];
  assign key_down = (key << 1) | KW'(child);

  always_comb begin
    trail_n = trail;
    key_n = key;
    pv_n = pv;
    pk_n = pk;
    pr_n = pr;
    pad_n = pad;
    ur_n = ur;
    gr_n = gr;
    case (op)
      3'd0: begin
        trail_n = '0;
        key_n = KW'(1);
        pv_n = 1'b0;
        pk_n = '0;
        pad_n = '0;
      end
      3'd1: begin
        key_n = a[KW-1:0];
        trail_n = b[TW-1:0];
      end
      3'd2: begin
        pad_n = key;
        ur_n = r0;
        gr_n = r1;
      end
      3'd3: begin
        key_n = key_down;
        trail_n = (trail << 1) | TW'(both);
        if (both) begin
          pv_n = 1'b1;
          pk_n = key_down ^ KW'(1);
          pr_n = r0;
        end
      end
      3'd4: trail_n = trail & ~a[TW-1:0];
      default: ;
    endcase
  end
endmodule
