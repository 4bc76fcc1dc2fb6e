#include "vk/recorder.h"

#include <algorithm>

#include "vk/context.h"
#include "vk/kernel.h"
#include "vk/result.h"

namespace auface::vk {

namespace {
constexpr VkPipelineStageFlags kWorkStages = VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT;
constexpr VkAccessFlags kWrites = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
constexpr VkAccessFlags kAll =
    VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
constexpr uint32_t kSetsPerPool = 256;
}  // namespace

Groups groups_1d(const Context& ctx, uint64_t groups) {
  const auto& maxc = ctx.caps().max_workgroup_count;
  if (groups == 0) return Groups{0, 1, 1};
  if (groups <= maxc[0]) return Groups{static_cast<uint32_t>(groups), 1, 1};
  const uint64_t y = ceil_div(groups, maxc[0]);
  if (y > maxc[1])
    throw Error(std::to_string(groups) + " workgroups exceed the device's grid (" + std::to_string(maxc[0]) + " x " +
                std::to_string(maxc[1]) + "); give each invocation more work");
  return Groups{maxc[0], static_cast<uint32_t>(y), 1};
}

Recorder::Recorder(Context& ctx, RecorderOptions options) : ctx_(ctx), opt_(std::move(options)) {
  VkDevice dev = ctx.device();
  VkCommandPoolCreateInfo pi{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pi.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  pi.queueFamilyIndex = ctx.caps().compute_queue_family;
  check(vkCreateCommandPool(dev, &pi, nullptr, &pool_), "vkCreateCommandPool (" + opt_.name + ")");
  VkCommandBufferAllocateInfo ai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  ai.commandPool = pool_;
  ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  ai.commandBufferCount = 1;
  VkFenceCreateInfo fi{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  try {
    check(vkAllocateCommandBuffers(dev, &ai, &cb_), "vkAllocateCommandBuffers (" + opt_.name + ")");
    check(vkCreateFence(dev, &fi, nullptr, &fence_), "vkCreateFence (" + opt_.name + ")");
    if (opt_.timing != Timing::None) {
      if (!ctx.caps().timestamps)
        throw Error("recorder '" + opt_.name +
                    "': timing was requested but the device's compute queue has no timestamps");
      VkQueryPoolCreateInfo qi{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
      qi.queryType = VK_QUERY_TYPE_TIMESTAMP;
      qi.queryCount = opt_.timing == Timing::PerOp ? opt_.max_timed_ops + 1 : 2;
      check(vkCreateQueryPool(dev, &qi, nullptr, &queries_), "vkCreateQueryPool (" + opt_.name + ")");
    }
  } catch (...) {
    if (fence_) vkDestroyFence(dev, fence_, nullptr);
    vkDestroyCommandPool(dev, pool_, nullptr);
    throw;
  }
}

Recorder::~Recorder() {
  if (in_flight_) {
    try {
      wait();
    } catch (...) {
      vkDeviceWaitIdle(ctx_.device());  // never destroy objects the GPU may still use
    }
  }
  VkDevice dev = ctx_.device();
  for (auto p : descriptor_pools_) vkDestroyDescriptorPool(dev, p, nullptr);
  if (queries_) vkDestroyQueryPool(dev, queries_, nullptr);
  vkDestroyFence(dev, fence_, nullptr);
  vkDestroyCommandPool(dev, pool_, nullptr);
}

void Recorder::require_recording(const char* what) const {
  if (!recording_) throw Error(std::string("recorder '") + opt_.name + "': " + what + " outside begin()/end()");
}

void Recorder::begin() {
  if (in_flight_) wait();
  check(vkResetCommandBuffer(cb_, 0), "vkResetCommandBuffer (" + opt_.name + ")");
  for (auto p : descriptor_pools_) check(vkResetDescriptorPool(ctx_.device(), p, 0), "vkResetDescriptorPool");
  ops_ = dispatches_ = barriers_ = 0;
  timestamps_ = timing_overflow_ = 0;
  labels_.clear();
  timings_.clear();
  written_.clear();
  read_.clear();
  keep_alive_.clear();
  current_pool_ = 0;
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  check(vkBeginCommandBuffer(cb_, &bi), "vkBeginCommandBuffer (" + opt_.name + ")");
  recording_ = true;
  recorded_ = false;
  // Work from earlier submissions (other recorders, uploads) becomes visible to this one.
  VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER, nullptr, kWrites | VK_ACCESS_HOST_WRITE_BIT, kAll};
  vkCmdPipelineBarrier(cb_, kWorkStages | VK_PIPELINE_STAGE_HOST_BIT, kWorkStages, 0, 1, &mb, 0, nullptr, 0, nullptr);
  if (queries_) {
    vkCmdResetQueryPool(cb_, queries_, 0, opt_.timing == Timing::PerOp ? opt_.max_timed_ops + 1 : 2);
    vkCmdWriteTimestamp(cb_, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, queries_, 0);
    timestamps_ = 1;
  }
}

bool Recorder::hazard(const Range& r, bool reads, bool writes) const {
  auto overlaps = [&](const Range& o) { return o.buffer == r.buffer && o.begin < r.end && r.begin < o.end; };
  if ((reads || writes) && std::any_of(written_.begin(), written_.end(), overlaps)) return true;  // RAW, WAW
  if (writes && std::any_of(read_.begin(), read_.end(), overlaps)) return true;                   // WAR
  return false;
}

void Recorder::track(const Range& r, bool reads, bool writes) {
  if (writes) written_.push_back(r);
  if (reads) read_.push_back(r);
}

void Recorder::emit_barrier() {
  VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER, nullptr, kWrites, kAll};
  vkCmdPipelineBarrier(cb_, kWorkStages, kWorkStages, 0, 1, &mb, 0, nullptr, 0, nullptr);
  written_.clear();
  read_.clear();
  ++barriers_;
}

void Recorder::barrier() {
  require_recording("barrier()");
  emit_barrier();
}

void Recorder::after_op(const std::string& label) {
  ++ops_;
  if (opt_.timing != Timing::PerOp) return;
  if (timestamps_ <= opt_.max_timed_ops) {
    vkCmdWriteTimestamp(cb_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, queries_, timestamps_++);
    labels_.push_back(label);
  } else {
    ++timing_overflow_;
  }
}

VkDescriptorSet Recorder::allocate_set(const Kernel& k) {
  VkDevice dev = ctx_.device();
  while (true) {
    if (current_pool_ == descriptor_pools_.size()) {
      VkDescriptorPoolSize size{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, kSetsPerPool * 16};
      VkDescriptorPoolCreateInfo pi{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
      pi.maxSets = kSetsPerPool;
      pi.poolSizeCount = 1;
      pi.pPoolSizes = &size;
      VkDescriptorPool pool = VK_NULL_HANDLE;
      check(vkCreateDescriptorPool(dev, &pi, nullptr, &pool), "vkCreateDescriptorPool (" + opt_.name + ")");
      descriptor_pools_.push_back(pool);
    }
    VkDescriptorSetLayout layout = k.set_layout();
    VkDescriptorSetAllocateInfo ai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
    ai.descriptorPool = descriptor_pools_[current_pool_];
    ai.descriptorSetCount = 1;
    ai.pSetLayouts = &layout;
    VkDescriptorSet set = VK_NULL_HANDLE;
    const VkResult r = vkAllocateDescriptorSets(dev, &ai, &set);
    if (r == VK_SUCCESS) return set;
    if (r != VK_ERROR_OUT_OF_POOL_MEMORY && r != VK_ERROR_FRAGMENTED_POOL) check(r, "vkAllocateDescriptorSets");
    ++current_pool_;
  }
}

void Recorder::dispatch_raw(const Kernel& k, const BufferView* buffers, size_t n, const void* push, uint32_t push_bytes,
                            Groups g, const std::string& label) {
  require_recording("dispatch()");
  const auto& L = k.layout();
  const Capabilities& caps = ctx_.caps();
  const std::string who = "kernel '" + k.name() + "'" + (label.empty() ? "" : " (" + label + ")");
  if (n != L.bindings.size())
    throw Error(who + " takes " + std::to_string(L.bindings.size()) + " buffers, got " + std::to_string(n));
  if (push_bytes != L.push_constant_bytes)
    throw Error(who + ": push-constant struct is " + std::to_string(push_bytes) + " bytes, the shader's block is " +
                std::to_string(L.push_constant_bytes) + " (the C++ mirror and the GLSL block disagree)");
  for (int a = 0; a < 3; ++a) {
    const uint32_t c = a == 0 ? g.x : a == 1 ? g.y : g.z;
    if (c > caps.max_workgroup_count[a])
      throw Error(who + ": " + std::to_string(c) + " workgroups in dimension " + std::to_string(a) +
                  " exceed the device limit " + std::to_string(caps.max_workgroup_count[a]) + " (use groups_1d)");
  }
  infos_.resize(n);
  bool need_barrier = false;
  for (size_t i = 0; i < n; ++i) {
    const BufferView& v = buffers[i];
    const BindingInfo& b = L.bindings[i];
    const std::string what = who + " binding " + std::to_string(i) + (b.name.empty() ? "" : " '" + b.name + "'");
    if (!v.valid()) throw Error(what + ": no buffer (empty view)");
    if (v.offset + v.size > v.buffer->size()) throw Error(what + ": view " + v.describe() + " is outside its buffer");
    if (v.offset % caps.min_storage_buffer_offset_alignment)
      throw Error(what + ": view " + v.describe() + " starts at an offset that is not a multiple of " +
                  std::to_string(caps.min_storage_buffer_offset_alignment) + " bytes (the device's storage alignment)");
    if (v.size > caps.max_storage_buffer_range)
      throw Error(what + ": view " + v.describe() + " is " + format_bytes(v.size) + "; the device binds at most " +
                  format_bytes(caps.max_storage_buffer_range) + " per storage buffer: split the tensor");
    infos_[i] = VkDescriptorBufferInfo{v.buffer->handle(), v.offset, v.size};
    need_barrier = need_barrier || hazard({v.buffer->handle(), v.offset, v.offset + v.size}, !b.writeonly, !b.readonly);
  }
  if (need_barrier && opt_.auto_barriers) emit_barrier();
  for (size_t i = 0; i < n; ++i) {
    const BufferView& v = buffers[i];
    const BindingInfo& b = L.bindings[i];
    track({v.buffer->handle(), v.offset, v.offset + v.size}, !b.writeonly, !b.readonly);
    if (keep_alive_.empty() || keep_alive_.back() != v.buffer) keep_alive_.push_back(v.buffer);
  }

  writes_.resize(n);
  for (size_t i = 0; i < n; ++i) {
    writes_[i] = VkWriteDescriptorSet{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    writes_[i].dstBinding = static_cast<uint32_t>(i);
    writes_[i].descriptorCount = 1;
    writes_[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    writes_[i].pBufferInfo = &infos_[i];
  }
  vkCmdBindPipeline(cb_, VK_PIPELINE_BIND_POINT_COMPUTE, k.pipeline());
  if (n > 0) {
    if (k.push_descriptors()) {
      vkCmdPushDescriptorSetKHR(cb_, VK_PIPELINE_BIND_POINT_COMPUTE, k.pipeline_layout(), 0, static_cast<uint32_t>(n),
                                writes_.data());
    } else {
      VkDescriptorSet set = allocate_set(k);
      for (auto& w : writes_) w.dstSet = set;
      vkUpdateDescriptorSets(ctx_.device(), static_cast<uint32_t>(n), writes_.data(), 0, nullptr);
      vkCmdBindDescriptorSets(cb_, VK_PIPELINE_BIND_POINT_COMPUTE, k.pipeline_layout(), 0, 1, &set, 0, nullptr);
    }
  }
  if (push_bytes) vkCmdPushConstants(cb_, k.pipeline_layout(), VK_SHADER_STAGE_COMPUTE_BIT, 0, push_bytes, push);
  if (g.total() > 0) vkCmdDispatch(cb_, g.x, g.y, g.z);
  ++dispatches_;
  after_op(label.empty() ? k.name() : label);
}

static void check_transfer_view(const BufferView& v, const std::string& what) {
  if (!v.valid()) throw Error(what + ": no buffer (empty view)");
  if (v.offset + v.size > v.buffer->size()) throw Error(what + ": view " + v.describe() + " is outside its buffer");
}

void Recorder::copy(const BufferView& src, const BufferView& dst, const std::string& label) {
  require_recording("copy()");
  check_transfer_view(src, "copy source");
  check_transfer_view(dst, "copy destination");
  if (src.size != dst.size)
    throw Error("copy " + src.describe() + " -> " + dst.describe() + ": sizes differ (" + std::to_string(src.size) +
                " vs " + std::to_string(dst.size) + " bytes)");
  const Range rs{src.buffer->handle(), src.offset, src.offset + src.size};
  const Range rd{dst.buffer->handle(), dst.offset, dst.offset + dst.size};
  if (rs.buffer == rd.buffer && rs.begin < rd.end && rd.begin < rs.end)
    throw Error("copy " + src.describe() + " -> " + dst.describe() + ": source and destination overlap");
  if (opt_.auto_barriers && (hazard(rs, true, false) || hazard(rd, false, true))) emit_barrier();
  track(rs, true, false);
  track(rd, false, true);
  keep_alive_.push_back(src.buffer);
  keep_alive_.push_back(dst.buffer);
  VkBufferCopy region{src.offset, dst.offset, src.size};
  vkCmdCopyBuffer(cb_, src.buffer->handle(), dst.buffer->handle(), 1, &region);
  after_op(label.empty() ? "copy" : label);
}

void Recorder::fill(const BufferView& dst, uint32_t pattern, const std::string& label) {
  require_recording("fill()");
  check_transfer_view(dst, "fill destination");
  if (dst.offset % 4 || dst.size % 4)
    throw Error("fill " + dst.describe() + ": offset and size must be multiples of 4");
  const Range rd{dst.buffer->handle(), dst.offset, dst.offset + dst.size};
  if (opt_.auto_barriers && hazard(rd, false, true)) emit_barrier();
  track(rd, false, true);
  keep_alive_.push_back(dst.buffer);
  vkCmdFillBuffer(cb_, dst.buffer->handle(), dst.offset, dst.size, pattern);
  after_op(label.empty() ? "fill" : label);
}

void Recorder::end() {
  require_recording("end()");
  // Results become visible to the host (mapped readback) once the fence signals.
  VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER, nullptr, kWrites, VK_ACCESS_HOST_READ_BIT};
  vkCmdPipelineBarrier(cb_, kWorkStages, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &mb, 0, nullptr, 0, nullptr);
  if (opt_.timing == Timing::Total) {
    vkCmdWriteTimestamp(cb_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, queries_, 1);
    timestamps_ = 2;
  }
  check(vkEndCommandBuffer(cb_), "vkEndCommandBuffer (" + opt_.name + ")");
  recording_ = false;
  recorded_ = true;
}

void Recorder::submit() {
  if (!recorded_) throw Error("recorder '" + opt_.name + "': submit() needs a finished recording (begin ... end)");
  if (in_flight_) wait();
  check(vkResetFences(ctx_.device(), 1, &fence_), "vkResetFences");
  VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cb_;
  {
    std::lock_guard lock(ctx_.queue_mutex());
    check(vkQueueSubmit(ctx_.queue(), 1, &si, fence_), "vkQueueSubmit (" + opt_.name + ")");
  }
  in_flight_ = true;
}

void Recorder::wait() {
  if (!in_flight_) return;
  const uint64_t ns = static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(timeout_).count());
  const VkResult r = vkWaitForFences(ctx_.device(), 1, &fence_, VK_TRUE, ns);
  if (r == VK_TIMEOUT)
    throw Error("recorder '" + opt_.name + "': the GPU did not finish within " +
                std::to_string(timeout_.count() / 1000) + " s (" + std::to_string(ops_) + " operations recorded)");
  in_flight_ = false;
  check(r, "vkWaitForFences (" + opt_.name + ")");
  if (queries_) read_timestamps();
}

void Recorder::read_timestamps() {
  timings_.clear();
  gpu_total_ns_ = 0;
  if (timestamps_ < 2) return;
  std::vector<uint64_t> t(timestamps_);
  check(vkGetQueryPoolResults(ctx_.device(), queries_, 0, timestamps_, t.size() * 8, t.data(), 8,
                              VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
        "vkGetQueryPoolResults (" + opt_.name + ")");
  const uint32_t bits = ctx_.caps().timestamp_valid_bits;
  const uint64_t mask = bits >= 64 ? ~0ull : ((1ull << bits) - 1);
  const double period = ctx_.caps().timestamp_period_ns;
  auto delta = [&](uint64_t a, uint64_t b) { return static_cast<double>((b - a) & mask) * period; };
  if (opt_.timing == Timing::PerOp)
    for (uint32_t i = 1; i < timestamps_; ++i) timings_.push_back({labels_[i - 1], delta(t[i - 1], t[i])});
  gpu_total_ns_ = delta(t[0], t[timestamps_ - 1]);
}

}  // namespace auface::vk
