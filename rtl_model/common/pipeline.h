#pragma once
// A fixed-latency, in-order pipeline: an operation issued in cycle c is done
// in cycle c + latency, and one may enter every `interval` cycles. Done
// operations that cannot leave (the next queue is full) stay at its end and,
// once it holds `depth` operations, stop new issues: the pipeline stalls.
#include <cstdint>

#include "rtl_model/common/component.h"
#include "rtl_model/common/queue.h"

namespace ts::rtl {

template <class T>
class Pipeline {
 public:
  void init(uint64_t latency, uint64_t interval) {
    latency_ = latency;
    interval_ = interval;
    depth_ = static_cast<uint32_t>(latency < 1 ? 1 : (latency > 4096 ? 4096 : latency));
    ops_.reserve(depth_);
  }
  bool empty() const { return ops_.empty(); }
  uint32_t size() const { return ops_.size(); }
  /// An operation may enter in cycle `now`.
  bool can_issue(uint64_t now) const { return now >= next_issue_ && ops_.size() < depth_; }
  void issue(const T& v, uint64_t now) {
    head_done_ = mask_select(ops_.empty(), now + latency_, head_done_);
    ops_.push({v, now + latency_});
    next_issue_ = now + interval_;
    ++issued_;
  }
  /// The oldest operation is done in cycle `now`.
  bool head_done(uint64_t now) const { return head_done_ <= now; }
  const T& head() const { return ops_.front().v; }
  /// The cycle the oldest operation is done; kNever when empty.
  uint64_t head_done_cycle() const { return head_done_; }
  T retire() {
    const T v = ops_.pop().v;
    head_done_ = mask_select(ops_.empty(), kNever, ops_.head_slot().done);
    return v;
  }
  /// The first cycle an issue can happen, given room.
  uint64_t next_issue() const { return next_issue_; }
  bool full() const { return ops_.size() >= depth_; }
  uint64_t issued() const { return issued_; }

 private:
  struct Op {
    T v{};
    uint64_t done = 0;
  };
  Fifo<Op> ops_;
  uint64_t latency_ = 1, interval_ = 1, next_issue_ = 0, issued_ = 0;
  /// The oldest operation's done cycle, kNever when empty: what every poll
  /// of head_done() reads, kept so that it is one compare.
  uint64_t head_done_ = kNever;
  uint32_t depth_ = 1;
};

}  // namespace ts::rtl
