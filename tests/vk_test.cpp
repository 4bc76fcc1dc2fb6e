#include "vk_test.h"

#include <cmath>

namespace auface::test {

vk::Context& shared_context() {
  static vk::Context* ctx = [] {
    vk::ContextOptions o;
    o.validation = true;
    o.print_validation = false;  // reported through the failing test instead
    o.pipeline_cache_dir = "off";
    return new vk::Context(o);  // lives until exit: destroyed after gtest would be too late
  }();
  return *ctx;
}

vk::Context& gpu_variant_context() {
  static vk::Context* ctx = [] {
    vk::ContextOptions o;
    o.validation = true;
    o.print_validation = false;
    o.pipeline_cache_dir = "off";
    o.kernel_variant = "gpu";
    return new vk::Context(o);
  }();
  return *ctx;
}

void expect_no_validation_messages(vk::Context& ctx) {
  for (const auto& m : ctx.instance().take_messages())
    ADD_FAILURE() << "Vulkan validation " << m.severity << " [" << m.id << "]: " << m.text;
}

std::vector<float> random_floats(size_t n, uint32_t seed, float lo, float hi) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> dist(lo, hi);
  std::vector<float> v(n);
  for (auto& x : v) x = dist(rng);
  return v;
}

std::vector<double> randn_f32(size_t n, uint32_t seed, double scale) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, scale);
  std::vector<double> v(n);
  for (auto& x : v) x = float(g(rng));
  return v;
}

std::vector<float> to_f32(const std::vector<double>& v) { return std::vector<float>(v.begin(), v.end()); }

void expect_close(const std::vector<float>& got, const std::vector<double>& want, double rel, const char* name) {
  ASSERT_EQ(got.size(), want.size()) << name;
  double scale = 0;
  for (double x : want) scale = std::max(scale, std::abs(x));
  for (size_t i = 0; i < got.size(); ++i) ASSERT_NEAR(got[i], want[i], rel * scale) << name << "[" << i << "]";
}

}  // namespace auface::test

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
