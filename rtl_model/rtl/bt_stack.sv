// bt_stack: the stack baseline's on-chip stack for one ray slot (Aila and
// Laine's while-while traversal pushes the far child), as synthesized for
// area and timing (scripts/synth.sh, block "stack"): N entries of node
// references and a depth of up to 64 (kStackEntries). Entries 0 .. N-1 are
// on chip; a push beyond them is a spill (the entry goes to memory,
// `spill`), and popping one of those is a fill (`fill`: its memory read
// follows). bt_unit holds the same stack per slot in its register file.
module bt_stack #(
    parameter int N = 8,    // stack.onchip_entries
    parameter int RW = 32,  // entry bits (a node reference)
    localparam int IW = (N <= 1) ? 1 : $clog2(N)
) (
    input  logic          clk,
    input  logic          rst,
    input  logic          push,
    input  logic [RW-1:0] push_ref,
    input  logic          pop,
    output logic          spill,     // this push goes to memory (entry `depth`)
    output logic          fill,      // this pop reads memory (entry `depth` - 1)
    output logic [RW-1:0] pop_ref,   // the popped entry when on chip
    output logic [6:0]    depth
);
  logic [RW-1:0] mem[N];
  logic [6:0] below;
  assign below = depth - 7'd1;
  assign spill = push & (depth >= 7'(N));
  assign fill = pop & (below >= 7'(N));
  assign pop_ref = mem[below[IW-1:0]];
  always_ff @(posedge clk) begin
    if (rst) depth <= '0;
    else if (push) begin
      if (depth < 7'(N)) mem[depth[IW-1:0]] <= push_ref;
      depth <= depth + 7'd1;
    end else if (pop) depth <= below;
  end
endmodule
