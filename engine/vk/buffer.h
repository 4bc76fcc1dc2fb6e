#pragma once
// Device memory: buffers, views into them, and an arena that sub-allocates from one
// buffer so that a training step allocates nothing.
//
// Two kinds of buffer:
//  - Device: where kernels read and write. On unified-memory devices (lavapipe, integrated
//    GPUs) it is mapped and written directly; on discrete GPUs (or with
//    ContextOptions::force_staging) uploads and downloads go through a staging buffer.
//  - Host: host-visible, coherent where possible (cached preferred); for staging and for
//    small readbacks the host polls.
#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "vk/api.h"

namespace auface::vk {

class Context;

enum class MemoryKind { Device, Host };

class Buffer {
 public:
  Buffer(Context& ctx, uint64_t bytes, MemoryKind kind, std::string name);
  ~Buffer();
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;

  static std::shared_ptr<Buffer> create(Context& ctx, uint64_t bytes, MemoryKind kind, std::string name) {
    return std::make_shared<Buffer>(ctx, bytes, kind, std::move(name));
  }

  Context& context() const { return ctx_; }
  VkBuffer handle() const { return buffer_; }
  uint64_t size() const { return size_; }
  MemoryKind kind() const { return kind_; }
  const std::string& name() const { return name_; }
  // Host pointer when the host may access the memory directly, else nullptr.
  void* mapped() const { return mapped_; }

  // Blocking copies between host memory and [offset, offset + bytes) of this buffer.
  // They must not race with GPU work that uses the same bytes (the caller waits first).
  void upload(const void* src, uint64_t bytes, uint64_t offset = 0);
  void download(void* dst, uint64_t bytes, uint64_t offset = 0) const;

 private:
  void check_range(uint64_t offset, uint64_t bytes, const char* what) const;
  Context& ctx_;
  VkBuffer buffer_ = VK_NULL_HANDLE;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  uint64_t size_ = 0, allocation_size_ = 0;
  MemoryKind kind_;
  bool coherent_ = true;
  void* mapped_ = nullptr;
  std::string name_;
};

// A byte range of a buffer: what kernels bind, copies read and tensors live in.
struct BufferView {
  std::shared_ptr<Buffer> buffer;
  uint64_t offset = 0;
  uint64_t size = 0;

  bool valid() const { return buffer != nullptr && size > 0; }
  BufferView sub(uint64_t byte_offset, uint64_t bytes) const;  // checked
  std::string describe() const;                                // "'name'[offset, offset+size)"
};

// One device buffer sub-allocated by bumping an offset. Allocation is O(1) and touches no
// Vulkan memory call. mark()/release(mark) free everything allocated after the mark (stack
// order), so per-step temporaries are reused step after step.
class Arena {
 public:
  Arena(Context& ctx, uint64_t capacity_bytes, std::string name, MemoryKind kind = MemoryKind::Device);

  // `alignment` 0 means the device's storage-buffer offset alignment (at least 16 bytes).
  // Throws OutOfMemory-style auface::Error naming the arena, the request and the capacity.
  BufferView allocate(uint64_t bytes, const std::string& what, uint64_t alignment = 0);
  uint64_t mark() const { return used_; }
  void release(uint64_t mark);
  void reset() { release(0); }

  uint64_t used() const { return used_; }
  uint64_t peak() const { return peak_; }
  uint64_t capacity() const { return buffer_->size(); }
  const std::shared_ptr<Buffer>& buffer() const { return buffer_; }

 private:
  std::shared_ptr<Buffer> buffer_;
  uint64_t used_ = 0, peak_ = 0, alignment_ = 16;
};

}  // namespace auface::vk
