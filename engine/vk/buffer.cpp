#include "vk/buffer.h"

#include <algorithm>
#include <cstring>

#include "vk/context.h"
#include "vk/result.h"

namespace auface::vk {

Buffer::Buffer(Context& ctx, uint64_t bytes, MemoryKind kind, std::string name)
    : ctx_(ctx), size_(bytes), kind_(kind), name_(std::move(name)) {
  if (bytes == 0) throw Error("buffer '" + name_ + "': size must be positive");
  const Capabilities& caps = ctx.caps();
  if (bytes > caps.max_memory_allocation)
    throw OutOfMemory(VK_ERROR_OUT_OF_DEVICE_MEMORY,
                      "allocating buffer '" + name_ + "' (the device's largest single allocation is " +
                          format_bytes(caps.max_memory_allocation) + ")",
                      bytes);
  VkDevice dev = ctx.device();
  VkBufferCreateInfo bi{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bi.size = bytes;
  bi.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT;
  bi.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  check(vkCreateBuffer(dev, &bi, nullptr, &buffer_), "vkCreateBuffer ('" + name_ + "')", bytes);

  VkMemoryRequirements req{};
  vkGetBufferMemoryRequirements(dev, buffer_, &req);
  const uint32_t type = ctx.memory_type(req.memoryTypeBits, kind == MemoryKind::Device);
  if (type == UINT32_MAX) {
    vkDestroyBuffer(dev, buffer_, nullptr);
    throw Error("buffer '" + name_ + "': the device has no suitable memory type");
  }
  VkMemoryAllocateInfo ai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
  ai.allocationSize = req.size;
  ai.memoryTypeIndex = type;
  try {
    memory_ = ctx.allocate(ai, "buffer '" + name_ + "'");
  } catch (...) {
    vkDestroyBuffer(dev, buffer_, nullptr);
    throw;
  }
  allocation_size_ = req.size;
  check(vkBindBufferMemory(dev, buffer_, memory_, 0), "vkBindBufferMemory ('" + name_ + "')");
  coherent_ = ctx.memory_type_coherent(type);
  const bool map =
      ctx.memory_type_host_visible(type) && (kind == MemoryKind::Host || (!ctx.force_staging() && caps.unified_memory));
  if (map) check(vkMapMemory(dev, memory_, 0, VK_WHOLE_SIZE, 0, &mapped_), "vkMapMemory ('" + name_ + "')");
  ctx.set_name(VK_OBJECT_TYPE_BUFFER, reinterpret_cast<uint64_t>(buffer_), name_);
}

Buffer::~Buffer() {
  VkDevice dev = ctx_.device();
  if (mapped_) vkUnmapMemory(dev, memory_);
  if (buffer_) vkDestroyBuffer(dev, buffer_, nullptr);
  if (memory_) ctx_.free(memory_, allocation_size_);
}

void Buffer::check_range(uint64_t offset, uint64_t bytes, const char* what) const {
  if (offset > size_ || bytes > size_ - offset)
    throw Error(std::string(what) + " of " + std::to_string(bytes) + " bytes at offset " + std::to_string(offset) +
                " is outside buffer '" + name_ + "' (" + std::to_string(size_) + " bytes)");
}

static VkMappedMemoryRange whole(VkDeviceMemory m) {
  VkMappedMemoryRange r{VK_STRUCTURE_TYPE_MAPPED_MEMORY_RANGE};
  r.memory = m;
  r.offset = 0;
  r.size = VK_WHOLE_SIZE;
  return r;
}

void Buffer::upload(const void* src, uint64_t bytes, uint64_t offset) {
  check_range(offset, bytes, "upload");
  if (bytes == 0) return;
  if (mapped_) {
    std::memcpy(static_cast<char*>(mapped_) + offset, src, bytes);
    if (!coherent_) {
      auto r = whole(memory_);
      check(vkFlushMappedMemoryRanges(ctx_.device(), 1, &r), "vkFlushMappedMemoryRanges ('" + name_ + "')");
    }
    return;
  }
  ctx_.staged_upload(buffer_, offset, src, bytes);
}

void Buffer::download(void* dst, uint64_t bytes, uint64_t offset) const {
  check_range(offset, bytes, "download");
  if (bytes == 0) return;
  if (mapped_) {
    if (!coherent_) {
      auto r = whole(memory_);
      check(vkInvalidateMappedMemoryRanges(ctx_.device(), 1, &r), "vkInvalidateMappedMemoryRanges ('" + name_ + "')");
    }
    std::memcpy(dst, static_cast<const char*>(mapped_) + offset, bytes);
    return;
  }
  ctx_.staged_download(buffer_, offset, dst, bytes);
}

BufferView BufferView::sub(uint64_t byte_offset, uint64_t bytes) const {
  if (byte_offset > size || bytes > size - byte_offset)
    throw Error("view [" + std::to_string(byte_offset) + ", " + std::to_string(byte_offset + bytes) + ") is outside " +
                describe());
  return BufferView{buffer, offset + byte_offset, bytes};
}

std::string BufferView::describe() const {
  return "'" + (buffer ? buffer->name() : std::string("<null>")) + "'[" + std::to_string(offset) + ", " +
         std::to_string(offset + size) + ")";
}

Arena::Arena(Context& ctx, uint64_t capacity_bytes, std::string name, MemoryKind kind)
    : buffer_(Buffer::create(ctx, capacity_bytes, kind, std::move(name))),
      alignment_(std::max<uint64_t>(16, ctx.caps().min_storage_buffer_offset_alignment)) {}

BufferView Arena::allocate(uint64_t bytes, const std::string& what, uint64_t alignment) {
  if (bytes == 0) throw Error("arena '" + buffer_->name() + "': zero-byte allocation for '" + what + "'");
  const uint64_t align = alignment ? std::max(alignment, alignment_) : alignment_;
  if (align & (align - 1)) throw Error("arena alignment must be a power of two (got " + std::to_string(align) + ")");
  const uint64_t start = (used_ + align - 1) & ~(align - 1);
  if (start > capacity() || bytes > capacity() - start)
    throw Error("arena '" + buffer_->name() + "' is full: '" + what + "' needs " + format_bytes(bytes) + ", " +
                format_bytes(capacity() - std::min(capacity(), start)) + " of " + format_bytes(capacity()) +
                " are left; create the arena with at least " + format_bytes(start + bytes));
  used_ = start + bytes;
  peak_ = std::max(peak_, used_);
  return BufferView{buffer_, start, bytes};
}

void Arena::release(uint64_t mark) {
  if (mark > used_) throw Error("arena '" + buffer_->name() + "': release to a mark above the current use");
  used_ = mark;
}

}  // namespace auface::vk
