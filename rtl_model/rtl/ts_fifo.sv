// ts_fifo: a first-in first-out buffer that takes up to PUSHES entries a
// cycle and gives one, with fall-through: an entry pushed in a cycle in
// which the buffer is empty is at its head in that same cycle (the C++
// units' Fifo: an operation that finishes can leave in the cycle it
// finishes). The pushes of a cycle are packed: push_data[0 .. push_n-1],
// entered in that order. DEPTH need not be a power of two.
//
// Contract: count + push_n - pop <= DEPTH (the units' FIFOs hold at most one
// entry per ray slot, and DEPTH is the slot count); pop only when head_valid.
module ts_fifo #(
    parameter int WIDTH = 8,
    parameter int DEPTH = 32,
    parameter int PUSHES = 1,
    localparam int CW = $clog2(DEPTH + 1),
    localparam int PW = $clog2(PUSHES + 1),
    localparam int IW = (DEPTH <= 1) ? 1 : $clog2(DEPTH)
) (
    input  logic             clk,
    input  logic             rst,
    input  logic             en,                       // the unit's clock enable: a real cycle
    input  logic [PW-1:0]    push_n,
    input  logic [PUSHES*WIDTH-1:0] push_data,  // entry i in bits [i*WIDTH +: WIDTH]
    input  logic             pop,
    output logic             head_valid,
    output logic [WIDTH-1:0] head_data,
    output logic [CW-1:0]    count                      // entries held before this cycle's pushes and pop
);
  logic [WIDTH-1:0] mem[DEPTH];
  logic [IW-1:0] rd, wr;

  // Index arithmetic modulo DEPTH without a divider: every operand is below
  // DEPTH, so one conditional subtraction wraps.
  localparam int SUMW = IW + PW + 1;
  function automatic logic [IW-1:0] wrap_add(input logic [IW-1:0] a, input logic [PW-1:0] b);
    logic [SUMW-1:0] s;
    s = SUMW'(a) + SUMW'(b);
    if (s >= SUMW'(DEPTH)) s = s - SUMW'(DEPTH);
    wrap_add = s[IW-1:0];
  endfunction

  assign head_valid = (count != '0) | (push_n != '0);
  assign head_data = (count != '0) ? mem[rd] : push_data[WIDTH-1:0];

  always_ff @(posedge clk) begin
    if (rst) begin
      rd <= '0;
      wr <= '0;
      count <= '0;
    end else if (en) begin
      for (int i = 0; i < PUSHES; i++)
        if (PW'(i) < push_n) mem[wrap_add(wr, PW'(i))] <= push_data[i*WIDTH +: WIDTH];
      wr <= wrap_add(wr, push_n);
      if (pop) rd <= wrap_add(rd, PW'(1));
      count <= count + CW'(push_n) - CW'(pop);
    end
  end
endmodule
