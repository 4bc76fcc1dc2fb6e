#include "vk_test.h"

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

}  // namespace auface::test

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
