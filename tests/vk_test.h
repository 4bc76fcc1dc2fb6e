#pragma once
// Shared test fixture: one Vulkan context per test process with the validation layer on.
// Every validation message that arrives during a test fails that test.
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "tensor.h"
#include "vk/context.h"
#include "vk/kernel.h"
#include "vk/recorder.h"

namespace auface::test {

vk::Context& shared_context();
// A second context on the same device with the GPU build of the two-build kernels
// (vk/context.h, "Kernel variants"), so lavapipe runs also check what GPUs run.
vk::Context& gpu_variant_context();
// Fails the current test for each validation message collected on `ctx` since the last call.
void expect_no_validation_messages(vk::Context& ctx);

class VkTest : public ::testing::Test {
 protected:
  vk::Context& ctx() { return shared_context(); }
  void SetUp() override { shared_context().instance().take_messages(); }
  void TearDown() override { expect_no_validation_messages(shared_context()); }
};

std::vector<float> random_floats(size_t n, uint32_t seed, float lo = -1.0f, float hi = 1.0f);
// Normal samples rounded to f32, so the double reference sees exactly what the GPU gets.
std::vector<double> randn_f32(size_t n, uint32_t seed, double scale);
std::vector<float> to_f32(const std::vector<double>& v);
// Every element within rel x max|want| (a scale-aware tolerance for GPU vs reference).
void expect_close(const std::vector<float>& got, const std::vector<double>& want, double rel, const char* name);

}  // namespace auface::test
