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
    ops_.push({v, now + latency_});
    next_issue_ = now + interval_;
    ++issued_;
  }
  /// The oldest operation is done in cycle `now`.
  bool head_done(uint64_t now) const { return !ops_.empty() && ops_.front().done <= now; }
  const T& head() const { return ops_.front().v; }
  /// The cycle the oldest operation is done; kNever when empty.
  uint64_t head_done_cycle() const { return ops_.empty() ? kNever : ops_.front().done; }
  T retire() { return ops_.pop().v; }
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
  uint32_t depth_ = 1;
};

}  // namespace ts::rtl
