#pragma once
// Valid/ready hand-offs between units: a bounded FIFO that behaves like a
// registered pipeline stage. An entry pushed in cycle c is visible to the
// consumer from c+1, and room freed by a pop in cycle c is offered to
// producers from c+1; so what happens in a cycle does not depend on the order
// in which the units operate in it.
#include <algorithm>
#include <cstdint>
#include <limits>
#include <vector>

#include "core/error.h"

// Checks of the queues' own contracts (a full push, an empty pop): bugs of
// the model, checked in debug builds; release builds run them in the
// hottest loop of the simulator, so there they compile away.
#ifdef NDEBUG
#define TS_QUEUE_ASSERT(cond, msg) ((void)0)
#else
#define TS_QUEUE_ASSERT(cond, msg) TS_ASSERT(cond, msg)
#endif

namespace ts::rtl {

/// `c ? a : b` with masks: for the selects the host would otherwise branch
/// on, whose conditions are simulation data it mispredicts.
inline uint64_t mask_select(bool c, uint64_t a, uint64_t b) {
  const uint64_t m = 0 - static_cast<uint64_t>(c);
  return (a & m) | (b & ~m);
}

template <class T>
class Queue {
 public:
  /// Wake-ups for the top level's event list: a push makes the consumer's
  /// next event at most the cycle after; a pop from a full queue does the
  /// same for every producer (room for them from the next cycle). Optional.
  void set_consumer_wake(uint64_t* w) { consumer_wake_ = w; }
  void add_producer_wake(uint64_t* w) {
    TS_ASSERT(producers_ < kMaxProducers, "too many producers for one queue");
    producer_wake_[producers_++] = w;
  }

  /// Capacity in entries (>= 1).
  void init(uint32_t capacity) {
    TS_ASSERT(capacity >= 1, "a queue needs room for one entry");
    cap_ = capacity;
    buf_.assign(capacity, Entry{});
    head_ = size_ = 0;
    head_visible_ = std::numeric_limits<uint64_t>::max();
  }
  uint32_t capacity() const { return cap_; }
  uint32_t size() const { return size_; }
  bool empty() const { return size_ == 0; }

  /// Ready: room for one more entry in cycle `now`.
  bool can_push(uint64_t now) const { return size_ + (pop_cycle_ == now ? pops_ : 0u) < cap_; }
  /// Valid: caller checked can_push(now).
  void push(const T& v, uint64_t now) {
    TS_QUEUE_ASSERT(can_push(now), "push into a full queue");
    uint32_t i = head_ + size_;
    if (i >= cap_) i -= cap_;
    buf_[i].v = v;
    buf_[i].visible = now + 1;
    head_visible_ = mask_select(size_ == 0, now + 1, head_visible_);
    ++size_;
    // Lowered without a branch on whether it lowers (data: the host would
    // mispredict it); whether there is a consumer never changes.
    if (consumer_wake_) *consumer_wake_ = std::min(*consumer_wake_, now + 1);
  }
  /// An entry the consumer may take in cycle `now` (one compare: the head's
  /// visible cycle is kept, max when the queue is empty).
  bool can_pop(uint64_t now) const { return head_visible_ <= now; }
  const T& front() const { return buf_[head_].v; }
  T pop(uint64_t now) {
    TS_QUEUE_ASSERT(can_pop(now), "pop from an empty queue");
    // Only a full queue can have refused a producer (room never grows within
    // a cycle), so only then does the room freed here wake the producers.
    const bool was_full = !can_push(now);
    T v = buf_[head_].v;
    ++head_;
    // The wrap with a mask: GCC made a branch of the select `head_ == cap_ ? 0 : head_`.
    head_ -= cap_ & (0u - static_cast<uint32_t>(head_ == cap_));
    --size_;
    head_visible_ = mask_select(size_ == 0, std::numeric_limits<uint64_t>::max(), buf_[head_].visible);
    if (pop_cycle_ != now) {
      pop_cycle_ = now;
      pops_ = 0;
    }
    ++pops_;
    if (was_full)
      for (uint32_t k = 0; k < producers_; ++k) *producer_wake_[k] = std::min(*producer_wake_[k], now + 1);
    return v;
  }
  /// The cycle the head becomes visible; kNever-like max when empty.
  uint64_t head_visible() const { return head_visible_; }
  /// The cycle after `now` at which an entry becomes visible to the consumer
  /// (max when none does): it changes the consumer's accounting (it holds
  /// work from then), even when the consumer cannot take it yet.
  uint64_t arrival_after(uint64_t now) const {
    return head_visible_ > now ? head_visible_ : std::numeric_limits<uint64_t>::max();
  }
  /// The i-th entry from the head (diagnostics).
  const T& at(uint32_t i) const {
    uint32_t j = head_ + i;
    if (j >= cap_) j -= cap_;
    return buf_[j].v;
  }

 private:
  struct Entry {
    T v{};
    uint64_t visible = 0;
  };
  static constexpr uint32_t kMaxProducers = 8;
  std::vector<Entry> buf_;
  uint32_t cap_ = 0, head_ = 0, size_ = 0;
  /// The cycle the head entry is visible from (max when empty): what every
  /// poll of can_pop() reads, kept so that it is one load.
  uint64_t head_visible_ = std::numeric_limits<uint64_t>::max();
  uint64_t pop_cycle_ = std::numeric_limits<uint64_t>::max();
  uint32_t pops_ = 0;
  uint64_t* consumer_wake_ = nullptr;
  uint64_t* producer_wake_[kMaxProducers] = {};
  uint32_t producers_ = 0;
};

/// An unbounded-by-construction FIFO (its users hold at most one entry per
/// ray slot): a ring of a power-of-two size that grows only while warming up.
template <class T>
class Fifo {
 public:
  void reserve(uint32_t n) {
    if (n > cap_) grow(n);
  }
  bool empty() const { return size_ == 0; }
  uint32_t size() const { return size_; }
  void push(const T& v) {
    if (size_ == cap_) grow(cap_ * 2);
    buf_[(head_ + size_) & mask_] = v;
    ++size_;
  }
  const T& front() const { return buf_[head_]; }
  T& front() { return buf_[head_]; }
  /// The head's slot of the ring, stale when empty; there is one after reserve().
  const T& head_slot() const { return buf_[head_]; }
  const T& at(uint32_t i) const { return buf_[(head_ + i) & mask_]; }
  T pop() {
    T v = buf_[head_];
    head_ = (head_ + 1) & mask_;
    --size_;
    return v;
  }

 private:
  void grow(uint32_t n) {
    uint32_t c = 8;
    while (c < n) c *= 2;
    std::vector<T> nb(c);
    for (uint32_t i = 0; i < size_; ++i) nb[i] = at(i);
    buf_.swap(nb);
    cap_ = c;
    mask_ = c - 1;
    head_ = 0;
  }
  std::vector<T> buf_;
  uint32_t head_ = 0, size_ = 0, cap_ = 0, mask_ = 0;
};

/// Work that completes at a known cycle, taken out in order of that cycle
/// (then of arrival): memory replies, which hits and misses reorder. A
/// binary heap of compact items (16 bytes for a T of up to 4 bytes).
template <class T>
class TimedHeap {
 public:
  void reserve(uint32_t n) { heap_.reserve(n); }
  bool empty() const { return heap_.empty(); }
  uint32_t size() const { return static_cast<uint32_t>(heap_.size()); }
  void push(uint64_t ready, const T& v) {
    heap_.push_back({ready, seq_++, v});
    sift_up(heap_.size() - 1);
  }
  /// Cycle of the earliest entry; max when empty.
  uint64_t top_ready() const { return heap_.empty() ? std::numeric_limits<uint64_t>::max() : heap_[0].ready; }
  const T& top() const { return heap_[0].v; }
  T pop() {
    T v = heap_[0].v;
    heap_[0] = heap_.back();
    heap_.pop_back();
    if (!heap_.empty()) sift_down(0);
    return v;
  }
  /// Any entry (diagnostics), with its ready cycle.
  const T& at(uint32_t i, uint64_t* ready) const {
    *ready = heap_[i].ready;
    return heap_[i].v;
  }

 private:
  struct Item {
    uint64_t ready;
    uint32_t seq;  // arrival order for equal cycles; compared across wrap-around
    T v;
    bool before(const Item& o) const {
      return ready < o.ready || (ready == o.ready && static_cast<int32_t>(seq - o.seq) < 0);
    }
  };
  void sift_up(std::size_t i) {
    const Item x = heap_[i];
    while (i > 0) {
      const std::size_t p = (i - 1) / 2;
      if (!x.before(heap_[p])) break;
      heap_[i] = heap_[p];
      i = p;
    }
    heap_[i] = x;
  }
  void sift_down(std::size_t i) {
    const std::size_t n = heap_.size();
    const Item x = heap_[i];
    for (;;) {
      std::size_t m = 2 * i + 1;
      if (m >= n) break;
      if (m + 1 < n && heap_[m + 1].before(heap_[m])) ++m;
      if (!heap_[m].before(x)) break;
      heap_[i] = heap_[m];
      i = m;
    }
    heap_[i] = x;
  }
  std::vector<Item> heap_;
  uint32_t seq_ = 0;
};

/// Work that completes at a known cycle, like TimedHeap, for owners that
/// take every entry out in the cycle it is ready (the model's units do: a
/// reply's cycle is one of their events). Entries a fixed latency ahead
/// (set_lane: cache hits) go to a FIFO lane; others due within kBuckets
/// cycles sit in a ring of per-cycle FIFOs found through a bitmap, later ones
/// in a TimedHeap. Taken out in order of cycle, then of arrival, as from a
/// TimedHeap, at a fraction of the cost (no data-dependent sifting).
template <class T>
class TimingWheel {
 public:
  static constexpr uint32_t kBuckets = 512;  // a power of two
  static constexpr uint32_t kNone = 0xffffffffu;

  // The lane's ring has a head slot to read from the start (lane_first).
  TimingWheel() { lane_.reserve(8); }
  void reserve(uint32_t n) {
    pool_.reserve(n);
    free_.reserve(n);
    lane_.reserve(n);
  }
  /// Entries pushed exactly `latency` cycles ahead (a cache hit, the
  /// owner's common case) go to a FIFO lane instead of the wheel: their
  /// cycles only grow, so the lane is in order by itself. The order taken
  /// out is the same with or without the lane (cycle, then arrival).
  void set_lane(uint64_t latency) { lane_latency_ = latency; }
  bool empty() const { return size_ == 0; }
  uint32_t size() const { return size_; }

  /// Adds an entry ready at `ready` (> now: after the owner's current cycle).
  void push(uint64_t ready, const T& v, uint64_t now) {
    TS_QUEUE_ASSERT(ready > now, "an entry must be ready after the cycle it is added in");
    ++size_;
    const uint32_t seq = seq_++;
    top_ = std::min(top_, ready);  // a select: hits and misses make the compare data
    if (ready - now == lane_latency_) {
      lane_.push(LaneEntry{ready, seq, v});
      return;
    }
    uint32_t idx;
    if (!free_.empty()) {
      idx = free_.back();
      free_.pop_back();
      pool_[idx] = Node{v, seq, kNone};
    } else {
      idx = static_cast<uint32_t>(pool_.size());
      pool_.push_back(Node{v, seq, kNone});
    }
    if (ready - now >= kBuckets) {
      far_.push(ready, idx);
      wheel_top_ = std::min(wheel_min_, far_.top_ready());
      return;
    }
    const uint32_t b = static_cast<uint32_t>(ready) & (kBuckets - 1);
    Bucket& k = buckets_[b];
    if (k.head == kNone) {
      k.head = k.tail = idx;
      k.ready = ready;
      bits_[b >> 6] |= 1ull << (b & 63);
    } else {
      TS_QUEUE_ASSERT(k.ready == ready, "timing wheel: an entry was not taken out in its cycle");
      pool_[k.tail].next = idx;
      k.tail = idx;
    }
    wheel_min_ = std::min(wheel_min_, ready);
    wheel_top_ = std::min(wheel_min_, far_.top_ready());
  }
  /// Cycle of the earliest entry; max when empty.
  uint64_t top_ready() const { return top_; }
  /// Takes out the earliest entry; of entries of the same cycle, the one
  /// that arrived first (an entry that waited beyond the wheel arrived before
  /// any wheel entry of its cycle; lane and wheel are compared by arrival).
  T pop() {
    --size_;
    if (from_lane()) {
      const T v = lane_.pop().v;
      top_ = std::min(lane_first(), wheel_top_);
      return v;
    }
    uint32_t idx;
    if (!far_.empty() && far_.top_ready() <= wheel_min_) {
      idx = far_.pop();
    } else {
      const uint32_t b = static_cast<uint32_t>(wheel_min_) & (kBuckets - 1);
      Bucket& k = buckets_[b];
      idx = k.head;
      k.head = pool_[idx].next;
      if (k.head == kNone) {
        k.tail = kNone;
        bits_[b >> 6] &= ~(1ull << (b & 63));
        wheel_min_ = next_from(b);
      }
    }
    wheel_top_ = std::min(wheel_min_, far_.top_ready());
    top_ = std::min(lane_first(), wheel_top_);
    return release(idx);
  }
  /// The earliest entry (diagnostics), with its cycle.
  const T& top(uint64_t* ready) const {
    *ready = top_ready();
    if (from_lane()) return lane_.front().v;
    return pool_[wheel_top_index()].v;
  }

 private:
  struct Node {
    T v;
    uint32_t seq;  ///< arrival order, against the lane's entries of the same cycle
    uint32_t next;
  };
  struct LaneEntry {
    uint64_t ready;
    uint32_t seq;
    T v;
  };
  // The lane's first cycle, or max when it is empty (the ring's head slot
  // is always there to read: no branch on emptiness).
  uint64_t lane_first() const {
    return mask_select(lane_.empty(), std::numeric_limits<uint64_t>::max(), lane_.head_slot().ready);
  }
  // The wheel's (or the far heap's) first entry.
  uint32_t wheel_top_index() const {
    if (!far_.empty() && far_.top_ready() <= wheel_min_) return far_.top();
    return buckets_[static_cast<uint32_t>(wheel_min_) & (kBuckets - 1)].head;
  }
  // Whether the first entry out is the lane's: it is due first, or due in
  // the same cycle as the wheel's first and arrived before it.
  bool from_lane() const {
    if (lane_.empty()) return false;
    const LaneEntry& e = lane_.front();
    if (e.ready != wheel_top_) return e.ready < wheel_top_;
    return static_cast<int32_t>(e.seq - pool_[wheel_top_index()].seq) < 0;
  }
  T release(uint32_t idx) {
    free_.push_back(idx);
    return pool_[idx].v;
  }
  // The cycle of the first non-empty bucket after `b` (they are all later
  // than b's cycle and within the wheel), or max.
  uint64_t next_from(uint32_t b) const {
    constexpr uint32_t kWords = kBuckets / 64;
    uint32_t w = b >> 6;
    uint64_t word = bits_[w] & (~0ull << (b & 63));
    for (uint32_t k = 0; k <= kWords; ++k) {
      if (word) return buckets_[(w << 6) | static_cast<uint32_t>(__builtin_ctzll(word))].ready;
      w = (w + 1) & (kWords - 1);
      word = bits_[w];
    }
    return std::numeric_limits<uint64_t>::max();
  }
  struct Bucket {
    uint32_t head = kNone, tail = kNone;
    uint64_t ready = 0;
  };
  Fifo<LaneEntry> lane_;
  uint64_t lane_latency_ = 0;  ///< 0: no lane (an entry is never ready in its own cycle)
  std::vector<Node> pool_;
  std::vector<uint32_t> free_;
  Bucket buckets_[kBuckets];
  uint64_t bits_[kBuckets / 64] = {};
  TimedHeap<uint32_t> far_;
  uint64_t wheel_min_ = std::numeric_limits<uint64_t>::max();
  uint64_t wheel_top_ = std::numeric_limits<uint64_t>::max();  ///< min(wheel_min_, far_.top_ready())
  uint64_t top_ = std::numeric_limits<uint64_t>::max();        ///< min(the lane's first, wheel_top_)
  uint32_t seq_ = 0;
  uint32_t size_ = 0;
};

}  // namespace ts::rtl
