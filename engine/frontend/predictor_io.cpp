#include "frontend/predictor_io.h"

#include <dlib/image_processing/shape_predictor.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

namespace auface::frontend {

namespace {

// dlib's serialisation (dlib/serialize.h), decoded from memory. Integers: a control byte
// (bit 7: negative, for signed types; low 4 bits: the number of bytes that follow) and that
// many bytes, least significant first. Floats: a float_details, the integer mantissa then
// the integer exponent, value = ldexp(float(mantissa), exponent) but for three special
// exponents (inf, -inf, NaN). Containers: their size, then their elements; a matrix: -rows,
// -columns (the newer format; positive in the older one), then its elements row by row.
// Any inconsistency sets failed() and every later read returns 0.

// ldexp(x, e), as dlib computes it, without libm's call: for a normal 2^e the product is
// exact or rounded once, as ldexp rounds (x = float(mantissa) is exact for dlib's 24-bit
// mantissas either way); other exponents go to ldexp.
float scaled(float x, int e) {
  if (e < -126 || e > 127) return std::ldexp(x, e);
  const uint32_t bits = uint32_t(e + 127) << 23;
  float p;
  std::memcpy(&p, &bits, sizeof(p));
  return x * p;
}

class Reader {
 public:
  explicit Reader(std::string_view b) : p_(reinterpret_cast<const unsigned char*>(b.data())), end_(p_ + b.size()) {}
  bool failed() const { return failed_; }
  size_t left() const { return size_t(end_ - p_); }

  template <class T>
  T unsigned_int() {
    static_assert(!std::numeric_limits<T>::is_signed && sizeof(T) <= 8);
    if (failed_ || p_ == end_) return fail<T>();
    const unsigned size = *p_++ & 0x8Fu;  // dlib masks the 3 reserved bits; bit 7 makes it too big
    return T(bytes(size, sizeof(T)));
  }

  template <class T>
  T signed_int() {
    static_assert(std::numeric_limits<T>::is_signed && sizeof(T) <= 8);
    if (failed_ || p_ == end_) return fail<T>();
    const unsigned control = *p_++;
    const uint64_t magnitude = bytes(control & 0x0Fu, sizeof(T));
    // As dlib for every value T holds (the bytes, then negated), in unsigned arithmetic so
    // that a corrupt magnitude wraps instead of overflowing T.
    return T(control & 0x80u ? uint64_t(0) - magnitude : magnitude);
  }

  float real() {
    // The older format wrote numbers as text; its first byte always has one of the bits 0x70.
    if (failed_ || p_ == end_ || (*p_ & 0x70u) != 0) return fail<float>();
    const int64_t mantissa = signed_int<int64_t>();
    const int16_t exponent = signed_int<int16_t>();
    if (exponent < dlib::float_details::is_inf) return scaled(float(mantissa), exponent);
    if (exponent == dlib::float_details::is_inf) return std::numeric_limits<float>::infinity();
    if (exponent == dlib::float_details::is_ninf) return -std::numeric_limits<float>::infinity();
    return std::numeric_limits<float>::quiet_NaN();
  }

  // A container's size, refused when its elements (at least `min_bytes` each) cannot fit in
  // what is left: a corrupt size never allocates.
  size_t count(size_t min_bytes) {
    const unsigned long n = unsigned_int<unsigned long>();
    if (failed_ || n > left() / min_bytes) return fail<size_t>();
    return size_t(n);
  }

  // A dlib::matrix<float, 0, 1>.
  bool column(dlib::matrix<float, 0, 1>& m) {
    long rows = signed_int<long>(), cols = signed_int<long>();
    constexpr long lowest = std::numeric_limits<long>::min();
    if (rows == lowest || cols == lowest) return fail<bool>();
    if (rows < 0 || cols < 0) rows = -rows, cols = -cols;
    if (failed_ || cols != 1 || rows < 0 || size_t(rows) > left() / 4) return fail<bool>();
    m.set_size(rows);
    for (long r = 0; r < rows; ++r) m(r) = real();
    return !failed_;
  }

 private:
  template <class T>
  T fail() {
    failed_ = true;
    return T();
  }
  uint64_t bytes(unsigned size, size_t max) {
    if (size == 0 || size > max || left() < size) return fail<uint64_t>();
    uint64_t v = 0;
    for (unsigned i = size; i-- > 0;) v = (v << 8) | p_[i];
    p_ += size;
    return v;
  }

  const unsigned char* p_;
  const unsigned char* end_;
  bool failed_ = false;
};

bool same_bits(float a, float b) { return std::memcmp(&a, &b, sizeof(float)) == 0; }

// The feature pixel p with p - location(shape, anchor) == delta exactly, or false. a + d is
// usually such a p; when rounding loses a bit of d, a neighbouring float is. (Whether anchor is
// p's nearest part, as dlib's constructor will choose, the caller checks with dlib's encoding.)
bool feature_pixel(const dlib::matrix<float, 0, 1>& shape, unsigned long anchor, const dlib::vector<float, 2>& delta,
                   dlib::vector<float, 2>& p) {
  const dlib::vector<float, 2> a = dlib::impl::location(shape, anchor);
  for (int c = 0; c < 2; ++c) {
    float x = a(c) + delta(c);
    for (int step = 0; step < 8 && !same_bits(x - a(c), delta(c)); ++step)
      x = std::nextafter(
          x, x - a(c) < delta(c) ? std::numeric_limits<float>::infinity() : -std::numeric_limits<float>::infinity());
    if (!same_bits(x - a(c), delta(c))) return false;
    p(c) = x;
  }
  return true;
}

}  // namespace

bool read_shape_predictor(std::string_view bytes, dlib::shape_predictor& out) {
  Reader in(bytes);
  if (in.signed_int<int>() != 1 || in.failed()) return false;  // dlib's shape_predictor version 1
  dlib::matrix<float, 0, 1> initial;
  if (!in.column(initial) || initial.size() < 2 || initial.size() % 2 != 0) return false;
  const unsigned long parts = static_cast<unsigned long>(initial.size() / 2);

  std::vector<std::vector<dlib::impl::regression_tree>> forests(in.count(2));
  for (auto& forest : forests) {
    forest.resize(in.count(4));
    for (auto& tree : forest) {
      tree.splits.resize(in.count(6));
      for (auto& s : tree.splits) {
        s.idx1 = in.unsigned_int<unsigned long>();
        s.idx2 = in.unsigned_int<unsigned long>();
        s.thresh = in.real();
      }
      tree.leaf_values.resize(in.count(4));
      for (auto& leaf : tree.leaf_values)
        if (!in.column(leaf) || leaf.size() != initial.size()) return false;
      if (in.failed() || tree.leaf_values.size() != tree.splits.size() + 1) return false;
    }
  }
  std::vector<std::vector<unsigned long>> anchors(in.count(2));
  for (auto& a : anchors) {
    a.resize(in.count(2));
    for (auto& i : a) i = in.unsigned_int<unsigned long>();
  }
  std::vector<std::vector<dlib::vector<float, 2>>> deltas(in.count(2));
  for (auto& d : deltas) {
    d.resize(in.count(4));
    for (auto& v : d) {
      v.x() = in.real();
      v.y() = in.real();
    }
  }
  if (in.failed() || anchors.size() != forests.size() || deltas.size() != forests.size()) return false;

  // The feature pixels the constructor takes, and the check that it encodes them back into
  // the file's anchors and deltas (its own encoding function, bit for bit).
  std::vector<std::vector<dlib::vector<float, 2>>> pixels(forests.size());
  for (size_t c = 0; c < forests.size(); ++c) {
    const size_t n = anchors[c].size();
    if (deltas[c].size() != n) return false;
    for (const auto& tree : forests[c])
      for (const auto& s : tree.splits)
        if (s.idx1 >= n || s.idx2 >= n) return false;
    pixels[c].resize(n);
    for (size_t j = 0; j < n; ++j)
      if (anchors[c][j] >= parts || !feature_pixel(initial, anchors[c][j], deltas[c][j], pixels[c][j])) return false;
    std::vector<unsigned long> a;
    std::vector<dlib::vector<float, 2>> d;
    dlib::impl::create_shape_relative_encoding(initial, pixels[c], a, d);
    if (a != anchors[c]) return false;
    for (size_t j = 0; j < n; ++j)
      if (!same_bits(d[j].x(), deltas[c][j].x()) || !same_bits(d[j].y(), deltas[c][j].y())) return false;
  }
  out = dlib::shape_predictor(initial, forests, pixels);
  return true;
}

}  // namespace auface::frontend
