#pragma once
// Records many dispatches into one command buffer, inserting the barriers the data flow
// needs, submits it once and can submit it again unchanged (record once, resubmit while
// shapes stay the same). Optionally times every operation with GPU timestamps.
//
// Barriers: each dispatch declares its buffers; the kernel's reflection says which bindings
// it only reads. A barrier is inserted before an operation that reads or writes a byte range
// an earlier operation (since the last barrier) wrote, or that writes a range an earlier one
// read. Independent dispatches run without barriers between them.
#include <chrono>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <type_traits>
#include <vector>

#include "vk/api.h"
#include "vk/buffer.h"

namespace auface::vk {

class Context;
class Kernel;

// Workgroup counts. groups_1d() folds counts beyond the device's per-dimension limit into y;
// kernels then use flat_group_id() from shaders/common.glsl and guard the tail.
struct Groups {
  uint32_t x = 1, y = 1, z = 1;
  uint64_t total() const { return uint64_t(x) * y * z; }
};
Groups groups_1d(const Context& ctx, uint64_t groups);
inline uint64_t ceil_div(uint64_t a, uint64_t b) { return (a + b - 1) / b; }

struct OpTiming {
  std::string label;
  double gpu_ns = 0;  // from the previous timestamp to the end of this operation
};

// What the recorder times with GPU timestamps. A timestamp after every operation makes a
// software device such as lavapipe drain its pipeline there, so per-op timing costs time;
// Total brackets the whole submission with two timestamps and changes nothing inside.
enum class Timing { None, Total, PerOp };

struct RecorderOptions {
  Timing timing = Timing::None;
  uint32_t max_timed_ops = 4096;  // PerOp: capacity of the timestamp pool; more ops are counted as overflow
  std::string name = "recorder";
  // false: no automatic barriers, only explicit barrier() calls (for callers that place
  // their own; the tests use it to show that synchronization validation sees a missing one).
  bool auto_barriers = true;
};

class Recorder {
 public:
  explicit Recorder(Context& ctx, RecorderOptions options = {});
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  // Starts a new recording (drops the previous one). Waits for a submission in flight.
  void begin();

  // Records kernel(buffers...) with `push` as its push constants (a trivially copyable
  // struct whose size must equal the kernel's push-constant block; static_assert it there).
  template <class Push>
  void dispatch(const Kernel& k, std::initializer_list<BufferView> buffers, const Push& push, Groups g,
                const std::string& label = {}) {
    static_assert(std::is_trivially_copyable_v<Push>, "push constants must be trivially copyable");
    dispatch_raw(k, buffers.begin(), buffers.size(), &push, sizeof(Push), g, label);
  }
  void dispatch(const Kernel& k, std::initializer_list<BufferView> buffers, Groups g, const std::string& label = {}) {
    dispatch_raw(k, buffers.begin(), buffers.size(), nullptr, 0, g, label);
  }
  void dispatch_raw(const Kernel& k, const BufferView* buffers, size_t n, const void* push, uint32_t push_bytes,
                    Groups g, const std::string& label);

  void copy(const BufferView& src, const BufferView& dst, const std::string& label = {});
  // Fills with a repeated 32-bit pattern (offset and size multiples of 4).
  void fill(const BufferView& dst, uint32_t pattern, const std::string& label = {});
  // A full compute/transfer memory barrier, whatever the tracking says.
  void barrier();

  void end();
  void submit();  // asynchronous; the recording stays valid for the next submit()
  void wait();    // blocks until the submission completes; throws on device loss or timeout
  void run() {
    submit();
    wait();
  }

  Context& context() const { return ctx_; }
  bool recording() const { return recording_; }
  size_t op_count() const { return ops_; }
  size_t dispatch_count() const { return dispatches_; }
  size_t barrier_count() const { return barriers_; }
  // Per-operation times of the last completed submission (Timing::PerOp).
  const std::vector<OpTiming>& timings() const { return timings_; }
  // GPU time of the last completed submission (Timing::Total or PerOp).
  double gpu_total_ns() const { return gpu_total_ns_; }
  uint32_t timing_overflow() const { return timing_overflow_; }
  void set_wait_timeout(std::chrono::milliseconds t) { timeout_ = t; }

 private:
  struct Range {
    VkBuffer buffer;
    uint64_t begin, end;
  };
  void track(const Range& r, bool reads, bool writes);
  bool hazard(const Range& r, bool reads, bool writes) const;
  void emit_barrier();
  void after_op(const std::string& label);
  void require_recording(const char* what) const;
  void read_timestamps();
  VkDescriptorSet allocate_set(const Kernel& k);

  Context& ctx_;
  RecorderOptions opt_;
  VkCommandPool pool_ = VK_NULL_HANDLE;
  VkCommandBuffer cb_ = VK_NULL_HANDLE;
  VkFence fence_ = VK_NULL_HANDLE;
  VkQueryPool queries_ = VK_NULL_HANDLE;
  std::vector<VkDescriptorPool> descriptor_pools_;
  size_t current_pool_ = 0;
  std::vector<std::shared_ptr<Buffer>> keep_alive_;  // buffers the recording refers to
  bool recording_ = false, recorded_ = false, in_flight_ = false;
  size_t ops_ = 0, dispatches_ = 0, barriers_ = 0;
  uint32_t timestamps_ = 0, timing_overflow_ = 0;
  std::vector<std::string> labels_;
  std::vector<OpTiming> timings_;
  double gpu_total_ns_ = 0;
  std::vector<Range> written_, read_;
  std::vector<VkDescriptorBufferInfo> infos_;
  std::vector<VkWriteDescriptorSet> writes_;
  std::chrono::milliseconds timeout_{std::chrono::minutes(10)};
};

}  // namespace auface::vk
