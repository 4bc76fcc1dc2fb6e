#include "vk/reflect.h"

#include <algorithm>
#include <functional>
#include <map>
#include <set>
#include <unordered_map>

#include "error.h"

namespace auface::vk {

namespace {

// SPIR-V opcodes, decorations and storage classes used here (SPIR-V 1.5 specification).
enum : uint32_t {
  OpName = 5,
  OpExecutionMode = 16,
  OpTypeInt = 21,
  OpTypeFloat = 22,
  OpTypeVector = 23,
  OpTypeMatrix = 24,
  OpTypeArray = 28,
  OpTypeRuntimeArray = 29,
  OpTypeStruct = 30,
  OpTypePointer = 32,
  OpConstant = 43,
  OpConstantComposite = 44,
  OpSpecConstant = 50,
  OpSpecConstantComposite = 51,
  OpVariable = 59,
  OpDecorate = 71,
  OpMemberDecorate = 72,
  OpExecutionModeId = 331,
};
enum : uint32_t {
  DecSpecId = 1,
  DecBlock = 2,
  DecBufferBlock = 3,
  DecArrayStride = 6,
  DecMatrixStride = 7,
  DecBuiltIn = 11,
  DecNonWritable = 24,
  DecNonReadable = 25,
  DecBinding = 33,
  DecDescriptorSet = 34,
  DecOffset = 35,
};
enum : uint32_t { ScUniformConstant = 0, ScUniform = 2, ScPushConstant = 9, ScStorageBuffer = 12 };
enum : uint32_t { ModeLocalSize = 17, ModeLocalSizeId = 38, BuiltInWorkgroupSize = 25 };

struct Type {
  uint32_t op = 0;
  std::vector<uint32_t> args;  // operands after the result id
};

struct Module {
  std::unordered_map<uint32_t, Type> types;
  std::unordered_map<uint32_t, uint32_t> constants;      // id -> value (32-bit)
  std::unordered_map<uint32_t, uint32_t> constant_type;  // id -> result type
  std::unordered_map<uint32_t, std::vector<uint32_t>> composites;
  std::unordered_map<uint32_t, std::string> names;
  std::unordered_map<uint32_t, std::map<uint32_t, uint32_t>> decorations;  // id -> decoration -> literal
  std::map<std::pair<uint32_t, uint32_t>, std::map<uint32_t, uint32_t>> member_decorations;
  struct Var {
    uint32_t id, pointer_type, storage;
  };
  std::vector<Var> variables;
  std::array<uint32_t, 3> local_size{1, 1, 1};
  std::array<uint32_t, 3> local_size_ids{0, 0, 0};
};

std::string read_string(std::span<const uint32_t> w) {
  std::string s;
  for (uint32_t word : w)
    for (int b = 0; b < 4; ++b) {
      const char ch = static_cast<char>((word >> (8 * b)) & 0xff);
      if (ch == 0) return s;
      s.push_back(ch);
    }
  return s;
}

bool has(const std::map<uint32_t, uint32_t>& m, uint32_t key) { return m.count(key) != 0; }

// Errors name the kernel.
struct Fail {
  const std::string& kernel;
  Error operator()(const std::string& why) const { return Error("kernel '" + kernel + "': " + why); }
};

// Reads the instructions reflection needs (names, execution modes, types, constants,
// variables, decorations) into a Module.
Module parse_module(std::span<const uint32_t> words, const Fail& fail) {
  Module m;
  size_t i = 5;
  while (i < words.size()) {
    const uint32_t count = words[i] >> 16, op = words[i] & 0xffff;
    if (count == 0 || i + count > words.size()) throw fail("truncated SPIR-V instruction at word " + std::to_string(i));
    std::span<const uint32_t> a = words.subspan(i + 1, count - 1);  // operands
    switch (op) {
      case OpName:
        if (a.size() >= 2) m.names[a[0]] = read_string(a.subspan(1));
        break;
      case OpExecutionMode:
        if (a.size() >= 5 && a[1] == ModeLocalSize) m.local_size = {a[2], a[3], a[4]};
        break;
      case OpExecutionModeId:
        if (a.size() >= 5 && a[1] == ModeLocalSizeId) m.local_size_ids = {a[2], a[3], a[4]};
        break;
      case OpTypeInt:
      case OpTypeFloat:
      case OpTypeVector:
      case OpTypeMatrix:
      case OpTypeArray:
      case OpTypeRuntimeArray:
      case OpTypeStruct:
      case OpTypePointer:
        if (!a.empty()) m.types[a[0]] = Type{op, std::vector<uint32_t>(a.begin() + 1, a.end())};
        break;
      case OpConstant:
      case OpSpecConstant:
        if (a.size() >= 3) {
          m.constants[a[1]] = a[2];
          m.constant_type[a[1]] = a[0];
        }
        break;
      case OpConstantComposite:
      case OpSpecConstantComposite:
        if (a.size() >= 2) m.composites[a[1]] = std::vector<uint32_t>(a.begin() + 2, a.end());
        break;
      case OpVariable:
        if (a.size() >= 3) m.variables.push_back({a[1], a[0], a[2]});
        break;
      case OpDecorate:
        if (a.size() >= 2) m.decorations[a[0]][a[1]] = a.size() >= 3 ? a[2] : 0;
        break;
      case OpMemberDecorate:
        if (a.size() >= 3) m.member_decorations[{a[0], a[1]}][a[2]] = a.size() >= 4 ? a[3] : 0;
        break;
      default: break;
    }
    i += count;
  }

  return m;
}

// Workgroup size, and which axes come from specialisation constants: either LocalSizeId or
// the WorkgroupSize built-in.
void workgroup_size(const Module& m, KernelLayout& out) {
  out.local_size = m.local_size;
  auto spec_of = [&](uint32_t id, uint32_t axis) {
    if (auto c = m.constants.find(id); c != m.constants.end()) out.local_size[axis] = c->second;
    if (auto d = m.decorations.find(id); d != m.decorations.end() && has(d->second, DecSpecId))
      out.local_size_spec_id[axis] = static_cast<int32_t>(d->second.at(DecSpecId));
  };
  if (m.local_size_ids[0])
    for (uint32_t k = 0; k < 3; ++k) spec_of(m.local_size_ids[k], k);
  for (auto& [id, parts] : m.composites) {
    auto d = m.decorations.find(id);
    if (d == m.decorations.end() || !has(d->second, DecBuiltIn) || d->second.at(DecBuiltIn) != BuiltInWorkgroupSize)
      continue;
    for (uint32_t k = 0; k < 3 && k < parts.size(); ++k) spec_of(parts[k], k);
  }
}

// Byte size of a type as laid out in a block (offsets and strides come from decorations).
uint64_t block_size(const Module& m, const Fail& fail, uint32_t type, uint32_t matrix_stride) {
  auto t = m.types.find(type);
  if (t == m.types.end()) throw fail("unknown type id " + std::to_string(type) + " in a push-constant block");
  const Type& T = t->second;
  switch (T.op) {
    case OpTypeInt:
    case OpTypeFloat: return T.args.at(0) / 8;
    case OpTypeVector: return T.args.at(1) * block_size(m, fail, T.args.at(0), 0);
    case OpTypeMatrix: return T.args.at(1) * (matrix_stride ? matrix_stride : block_size(m, fail, T.args.at(0), 0));
    case OpTypeArray: {
      const uint64_t len = m.constants.at(T.args.at(1));
      auto d = m.decorations.find(type);
      const uint64_t stride = (d != m.decorations.end() && has(d->second, DecArrayStride))
                                  ? d->second.at(DecArrayStride)
                                  : block_size(m, fail, T.args.at(0), 0);
      return len * stride;
    }
    case OpTypeStruct: {
      uint64_t end = 0;
      for (uint32_t k = 0; k < T.args.size(); ++k) {
        auto md = m.member_decorations.find({type, k});
        const uint32_t offset =
            (md != m.member_decorations.end() && has(md->second, DecOffset)) ? md->second.at(DecOffset) : 0;
        const uint32_t ms =
            (md != m.member_decorations.end() && has(md->second, DecMatrixStride)) ? md->second.at(DecMatrixStride) : 0;
        end = std::max<uint64_t>(end, offset + block_size(m, fail, T.args[k], ms));
      }
      return end;
    }
    default: throw fail("unsupported type in a push-constant block (opcode " + std::to_string(T.op) + ")");
  }
}

// The push-constant block's size and the storage-buffer bindings (set 0, numbered 0..n-1).
void bindings(const Module& m, const Fail& fail, KernelLayout& out) {
  std::set<uint32_t> seen;
  for (const auto& v : m.variables) {
    if (v.storage == ScPushConstant) {
      const uint32_t pointee = m.types.at(v.pointer_type).args.at(1);
      out.push_constant_bytes = static_cast<uint32_t>(block_size(m, fail, pointee, 0));
      continue;
    }
    if (v.storage != ScStorageBuffer && v.storage != ScUniform && v.storage != ScUniformConstant) continue;
    auto d = m.decorations.find(v.id);
    if (d == m.decorations.end() || !has(d->second, DecBinding)) continue;
    const uint32_t set = has(d->second, DecDescriptorSet) ? d->second.at(DecDescriptorSet) : 0;
    if (set != 0) throw fail("uses descriptor set " + std::to_string(set) + "; auface kernels use set 0 only");
    const uint32_t pointee = m.types.at(v.pointer_type).args.at(1);
    auto sd = m.decorations.find(pointee);
    const bool buffer_block = v.storage == ScStorageBuffer ||
                              (v.storage == ScUniform && sd != m.decorations.end() && has(sd->second, DecBufferBlock));
    if (!buffer_block)
      throw fail("binding " + std::to_string(d->second.at(DecBinding)) +
                 " is not a storage buffer; auface kernels bind storage buffers only");
    BindingInfo b;
    b.binding = d->second.at(DecBinding);
    if (!seen.insert(b.binding).second) throw fail("binding " + std::to_string(b.binding) + " declared twice");
    b.readonly = has(d->second, DecNonWritable);
    b.writeonly = has(d->second, DecNonReadable);
    const Type& st = m.types.at(pointee);
    if (st.op == OpTypeStruct && !st.args.empty()) {
      bool all_ro = true, all_wo = true;
      for (uint32_t k = 0; k < st.args.size(); ++k) {
        auto md = m.member_decorations.find({pointee, k});
        all_ro = all_ro && md != m.member_decorations.end() && has(md->second, DecNonWritable);
        all_wo = all_wo && md != m.member_decorations.end() && has(md->second, DecNonReadable);
      }
      b.readonly = b.readonly || all_ro;
      b.writeonly = b.writeonly || all_wo;
    }
    if (auto n = m.names.find(v.id); n != m.names.end() && !n->second.empty())
      b.name = n->second;
    else if (auto tn = m.names.find(pointee); tn != m.names.end())
      b.name = tn->second;
    out.bindings.push_back(std::move(b));
  }
  std::sort(out.bindings.begin(), out.bindings.end(), [](auto& x, auto& y) { return x.binding < y.binding; });
  for (uint32_t k = 0; k < out.bindings.size(); ++k)
    if (out.bindings[k].binding != k)
      throw fail("bindings must be numbered 0..n-1 without gaps (missing binding " + std::to_string(k) + ")");
}

}  // namespace

KernelLayout reflect_spirv(std::span<const uint32_t> words, const std::string& kernel) {
  const Fail fail{kernel};
  if (words.size() < 5 || words[0] != 0x07230203u) throw fail("not a SPIR-V module (bad magic number)");
  const Module m = parse_module(words, fail);
  KernelLayout out;
  workgroup_size(m, out);
  bindings(m, fail, out);
  return out;
}

}  // namespace auface::vk
