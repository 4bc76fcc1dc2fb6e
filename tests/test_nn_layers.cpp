// CNN layers: double references checked by central differences, shaders checked against
// the references on random inputs, and bit-identical repeats.
#include <cmath>
#include <cstring>
#include <functional>

#include "nn/layers.h"
#include "op_check.h"
#include "vk_test.h"

namespace auface::test {
namespace {

// The module's tests (--gtest_filter=NnLayersTest.*): VkTest fails any validation message.
class NnLayersTest : public VkTest {};

using nn::ref::Vec;

Tensor up(vk::Context& c, const Vec& v, Shape s, const char* name) {
  return Tensor::from<float>(c, to_f32(v), std::move(s), name);
}
Tensor zeros(vk::Context& c, Shape s, const char* name) {
  Tensor t = Tensor::empty(c, std::move(s), DType::f32, name);
  t.fill(0.0f);
  return t;
}
void run(vk::Context& c, const std::function<void(vk::Recorder&)>& body) {
  vk::Recorder rec(c);
  rec.begin();
  body(rec);
  rec.end();
  rec.run();
}

const nn::ConvShape kConvShapes[] = {
    {2, 3, 7, 6, 5, 3, 3, 1, 1},    // 3x3 same padding
    {2, 4, 9, 8, 3, 3, 3, 2, 1},    // 3x3 stride 2
    {3, 5, 6, 6, 7, 1, 1, 1, 0},    // 1x1
    {2, 6, 7, 7, 4, 1, 1, 2, 0},    // 1x1 stride 2 (ResNet downsample)
    {1, 3, 11, 10, 4, 7, 7, 2, 3},  // 7x7 stride 2 (ResNet stem)
};

TEST(ConvRef, BackwardMatchesCentralDifferences) {
  for (const auto& s : kConvShapes) {
    const Vec x = randn_f32(size_t(shape_numel(s.x_shape())), 1, 1.0),
              w = randn_f32(size_t(shape_numel(s.w_shape())), 2, 0.5);
    const Vec r = randn_f32(size_t(shape_numel(s.y_shape())), 3, 1.0);
    Vec dx, dw;
    nn::ref::conv_backward(s, x, w, r, dx, dw);
    expect_gradient("conv dx", x, dx, [&](const Vec& v) { return dot(r, nn::ref::conv_forward(s, v, w)); },
                    {1e-6, 1e-6, 0});
    expect_gradient("conv dw", w, dw, [&](const Vec& v) { return dot(r, nn::ref::conv_forward(s, x, v)); },
                    {1e-6, 1e-6, 0});
  }
}

void check_conv(vk::Context& c) {
  std::vector<nn::ConvShape> shapes(std::begin(kConvShapes), std::end(kConvShapes));
  shapes.push_back({3, 70, 9, 9, 66, 3, 3, 1, 1});    // tiles: channels beyond 64, pixels not a multiple of 64
  shapes.push_back({1, 17, 12, 12, 80, 3, 3, 2, 1});  // one image: no split-K
  uint32_t seed = 10;
  for (const auto& s : shapes) {
    SCOPED_TRACE(s.describe());
    const Vec x = randn_f32(size_t(shape_numel(s.x_shape())), seed++, 1.0);
    const Vec w = randn_f32(size_t(shape_numel(s.w_shape())), seed++, 0.3);
    const Vec dy = randn_f32(size_t(shape_numel(s.y_shape())), seed++, 1.0);
    Tensor tx = up(c, x, s.x_shape(), "x"), tw = up(c, w, s.w_shape(), "w"), tdy = up(c, dy, s.y_shape(), "dy");
    Tensor ty = zeros(c, s.y_shape(), "y"), tdx = zeros(c, s.x_shape(), "dx"), tdw = zeros(c, s.w_shape(), "dw");
    Tensor scratch = nn::make_conv_wgrad_scratch(c, s);
    auto step = [&] {
      run(c, [&](vk::Recorder& rec) {
        nn::conv_forward(rec, s, tx, tw, ty);
        nn::conv_backward_input(rec, s, tdy, tw, tdx);
        nn::conv_backward_weight(rec, s, tdy, tx, tdw, scratch);
      });
      return std::array<std::vector<float>, 3>{ty.download<float>(), tdx.download<float>(), tdw.download<float>()};
    };
    const auto a = step();
    Vec rdx, rdw;
    nn::ref::conv_backward(s, x, w, dy, rdx, rdw);
    expect_close(a[0], nn::ref::conv_forward(s, x, w), 1e-5, "y");
    expect_close(a[1], rdx, 1e-5, "dx");
    expect_close(a[2], rdw, 1e-5, "dw");
    const auto b = step();
    for (int i = 0; i < 3; ++i) expect_same_bits(("output " + std::to_string(i)).c_str(), a[i], b[i]);
  }
}

TEST_F(NnLayersTest, ConvMatchesReferenceAndRepeatsBitExactly) { check_conv(ctx()); }

TEST_F(NnLayersTest, ConvGpuBuildMatchesReferenceAndRepeatsBitExactly) {
  check_conv(gpu_variant_context());
  expect_no_validation_messages(gpu_variant_context());
}

TEST_F(NnLayersTest, ConvRejectsWrongShapes) {
  const nn::ConvShape s{2, 3, 8, 8, 4, 3, 3, 1, 1};
  Tensor x = zeros(ctx(), {2, 3, 8, 8}, "x"), w = zeros(ctx(), {4, 3, 3, 3}, "w"),
         bad = zeros(ctx(), {2, 4, 7, 8}, "y");
  vk::Recorder rec(ctx());
  rec.begin();
  try {
    nn::conv_forward(rec, s, x, w, bad);
    FAIL() << "expected an error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("[2, 4, 8, 8]"), std::string::npos) << e.what();
  }
  EXPECT_THROW(nn::check_conv({1, 3, 2, 2, 4, 5, 5, 1, 0}), InputError);  // kernel larger than the padded input
  rec.end();
}

struct NormCase {
  nn::NormShape s;
  bool training, relu;
};
const NormCase kNormCases[] = {
    {{3, 4, 5, 3, nn::NormKind::Batch}, true, false},   {{3, 4, 5, 3, nn::NormKind::Batch}, true, true},
    {{2, 3, 4, 4, nn::NormKind::Batch}, false, true},   {{2, 6, 3, 5, nn::NormKind::Group, 3}, true, false},
    {{2, 8, 4, 3, nn::NormKind::Group, 2}, true, true},
};

TEST(NormRef, BackwardMatchesCentralDifferences) {
  for (const auto& c : kNormCases) {
    const auto& s = c.s;
    const Vec x = randn_f32(size_t(shape_numel(s.x_shape())), 4, 1.0), gam = randn_f32(size_t(s.C), 5, 1.0),
              bet = randn_f32(size_t(s.C), 6, 0.5), r = randn_f32(x.size(), 7, 1.0);
    Vec rm = randn_f32(size_t(s.C), 8, 0.3), rv(size_t(s.C));
    for (size_t i = 0; i < rv.size(); ++i) rv[i] = 0.5 + 0.1 * double(i);
    auto f = [&](const Vec& xv, const Vec& gv, const Vec& bv) {
      return dot(r, nn::ref::norm_forward(s, xv, gv, bv, rm, rv, c.training, c.relu).y);
    };
    const auto o = nn::ref::norm_forward(s, x, gam, bet, rm, rv, c.training, c.relu);
    Vec dx, dg, db;
    nn::ref::norm_backward(s, x, r, gam, bet, o.mean, o.invstd, c.training, c.relu, dx, dg, db);
    expect_gradient("norm dx", x, dx, [&](const Vec& v) { return f(v, gam, bet); }, {1e-6, 1e-5, 0});
    expect_gradient("norm dgamma", gam, dg, [&](const Vec& v) { return f(x, v, bet); }, {1e-6, 1e-5, 0});
    expect_gradient("norm dbeta", bet, db, [&](const Vec& v) { return f(x, gam, v); }, {1e-6, 1e-5, 0});
  }
}

TEST_F(NnLayersTest, NormMatchesReferenceAndRepeatsBitExactly) {
  std::vector<NormCase> cases(std::begin(kNormCases), std::end(kNormCases));
  cases.push_back({{2, 3, 23, 31, nn::NormKind::Batch}, true, true});  // planes beyond one workgroup's 1024
  uint32_t seed = 40;
  for (const auto& c : cases) {
    const auto& s = c.s;
    SCOPED_TRACE(std::to_string(int(s.kind)) + (c.training ? " train" : " eval") + (c.relu ? " relu" : ""));
    const Vec x = randn_f32(size_t(shape_numel(s.x_shape())), seed++, 2.0), gam = randn_f32(size_t(s.C), seed++, 1.0),
              bet = randn_f32(size_t(s.C), seed++, 0.5), dy = randn_f32(x.size(), seed++, 1.0);
    Vec rm = randn_f32(size_t(s.C), seed++, 0.3), rv(size_t(s.C));
    for (size_t i = 0; i < rv.size(); ++i) rv[i] = float(0.5 + 0.1 * double(i));
    const auto want = nn::ref::norm_forward(s, x, gam, bet, rm, rv, c.training, c.relu);
    Vec rdx, rdg, rdb;
    nn::ref::norm_backward(s, x, dy, gam, bet, want.mean, want.invstd, c.training, c.relu, rdx, rdg, rdb);
    auto step = [&] {
      Tensor tx = up(ctx(), x, s.x_shape(), "x"), tg = up(ctx(), gam, {s.C}, "gamma"),
             tb = up(ctx(), bet, {s.C}, "beta");
      Tensor trm = up(ctx(), rm, {s.C}, "rm"), trv = up(ctx(), rv, {s.C}, "rv"), tdy = up(ctx(), dy, s.x_shape(), "dy");
      Tensor mean = zeros(ctx(), {s.units()}, "mean"), invstd = zeros(ctx(), {s.units()}, "invstd");
      Tensor y = zeros(ctx(), s.x_shape(), "y"), dx = zeros(ctx(), s.x_shape(), "dx"), dg = zeros(ctx(), {s.C}, "dg"),
             db = zeros(ctx(), {s.C}, "db"), sums = zeros(ctx(), {2 * s.units()}, "sums");
      run(ctx(), [&](vk::Recorder& rec) {
        const nn::NormTensors t{tx, tg, tb, mean, invstd};
        nn::norm_forward(rec, s, t, trm, trv, y, {c.training, c.relu});
        nn::norm_backward(rec, s, t, tdy, sums, dx, dg, db, {c.training, c.relu});
      });
      return std::vector<std::vector<float>>{y.download<float>(),   dx.download<float>(),  dg.download<float>(),
                                             db.download<float>(),  trm.download<float>(), trv.download<float>(),
                                             mean.download<float>()};
    };
    const auto a = step();
    expect_close(a[0], want.y, 1e-5, "y");
    expect_close(a[1], rdx, 2e-5, "dx");
    expect_close(a[2], rdg, 2e-5, "dgamma");
    expect_close(a[3], rdb, 2e-5, "dbeta");
    expect_close(a[4], want.running_mean, 1e-5, "running_mean");
    expect_close(a[5], want.running_var, 1e-5, "running_var");
    expect_close(a[6], want.mean, 1e-5, "mean");
    const auto b = step();
    for (size_t i = 0; i < a.size(); ++i) expect_same_bits(("output " + std::to_string(i)).c_str(), a[i], b[i]);
  }
}

TEST(PoolRef, BackwardMatchesCentralDifferences) {
  const nn::PoolShape s{2, 3, 7, 8, 3, 2, 1};
  const Vec x = randn_f32(size_t(2 * 3 * 7 * 8), 11, 1.0), r = randn_f32(size_t(shape_numel(s.y_shape())), 12, 1.0);
  std::vector<int32_t> arg;
  nn::ref::maxpool_forward(s, x, arg);
  const Vec dx = nn::ref::maxpool_backward(s, r, arg);
  expect_gradient("maxpool dx", x, dx,
                  [&](const Vec& v) {
                    std::vector<int32_t> a;
                    return dot(r, nn::ref::maxpool_forward(s, v, a));
                  },
                  {1e-6, 1e-6, 0});
}

TEST_F(NnLayersTest, PoolingMatchesReferenceAndRepeatsBitExactly) {
  for (const nn::PoolShape s :
       {nn::PoolShape{2, 3, 7, 8, 3, 2, 1}, nn::PoolShape{1, 4, 16, 16, 3, 2, 1}, nn::PoolShape{2, 2, 5, 5, 2, 2, 0}}) {
    const int64_t nx = s.N * s.C * s.H * s.W;
    const Vec x = randn_f32(size_t(nx), 13, 1.0), dy = randn_f32(size_t(shape_numel(s.y_shape())), 14, 1.0);
    std::vector<int32_t> rarg;
    const Vec ry = nn::ref::maxpool_forward(s, x, rarg);
    const Vec rdx = nn::ref::maxpool_backward(s, dy, rarg);
    auto step = [&] {
      Tensor tx = up(ctx(), x, {s.N, s.C, s.H, s.W}, "x"), tdy = up(ctx(), dy, s.y_shape(), "dy");
      Tensor y = zeros(ctx(), s.y_shape(), "y"), dx = zeros(ctx(), {s.N, s.C, s.H, s.W}, "dx");
      Tensor arg = Tensor::empty(ctx(), s.y_shape(), DType::i32, "arg");
      Tensor avg = zeros(ctx(), {s.N, s.C}, "avg"), davg = zeros(ctx(), {s.N, s.C, s.H, s.W}, "davg");
      Tensor gavg = up(ctx(), Vec(x.begin(), x.begin() + s.N * s.C), {s.N, s.C}, "gavg");
      run(ctx(), [&](vk::Recorder& rec) {
        nn::maxpool_forward(rec, s, tx, y, arg);
        nn::maxpool_backward(rec, s, tdy, arg, dx);
        nn::avgpool_forward(rec, tx, avg);
        nn::avgpool_backward(rec, gavg, davg);
      });
      EXPECT_EQ(arg.download<int32_t>(), rarg);
      return std::vector<std::vector<float>>{y.download<float>(), dx.download<float>(), avg.download<float>(),
                                             davg.download<float>()};
    };
    const auto a = step();
    expect_close(a[0], ry, 1e-7, "maxpool y");
    expect_close(a[1], rdx, 1e-6, "maxpool dx");
    expect_close(a[2], nn::ref::avgpool_forward(s.N * s.C, s.H * s.W, x), 1e-6, "avgpool y");
    Vec rdavg(static_cast<size_t>(nx));
    for (int64_t i = 0; i < nx; ++i) rdavg[i] = x[size_t(i / (s.H * s.W))] / double(s.H * s.W);
    expect_close(a[3], rdavg, 1e-6, "avgpool dx");
    const auto b = step();
    for (size_t i = 0; i < a.size(); ++i) expect_same_bits(("output " + std::to_string(i)).c_str(), a[i], b[i]);
  }
}

TEST(LinearRef, BackwardMatchesCentralDifferences) {
  const int64_t B = 3, in = 5, out = 4;
  const Vec x = randn_f32(B * in, 15, 1.0), w = randn_f32(out * in, 16, 1.0), b = randn_f32(out, 17, 1.0),
            r = randn_f32(B * out, 18, 1.0);
  Vec dx, dw, db;
  nn::ref::linear_backward(B, in, out, x, w, r, dx, dw, db);
  expect_gradient("linear dx", x, dx,
                  [&](const Vec& v) { return dot(r, nn::ref::linear_forward(B, in, out, v, w, b)); }, {1e-6, 1e-6, 0});
  expect_gradient("linear dw", w, dw,
                  [&](const Vec& v) { return dot(r, nn::ref::linear_forward(B, in, out, x, v, b)); }, {1e-6, 1e-6, 0});
  expect_gradient("linear db", b, db,
                  [&](const Vec& v) { return dot(r, nn::ref::linear_forward(B, in, out, x, w, v)); }, {1e-6, 1e-6, 0});
}

TEST_F(NnLayersTest, LinearMatchesReferenceAndRepeatsBitExactly) {
  for (const auto& shape : {std::tuple<int64_t, int64_t, int64_t>{3, 5, 4}, {8, 130, 70}, {30, 512, 257}}) {
    // Plain variables, not a structured binding: clang 14's lambdas cannot capture those.
    const int64_t B = std::get<0>(shape), in = std::get<1>(shape), out = std::get<2>(shape);
    const Vec x = randn_f32(B * in, 19, 1.0), w = randn_f32(out * in, 20, 0.1), b = randn_f32(out, 21, 1.0),
              dy = randn_f32(B * out, 22, 1.0);
    Vec rdx, rdw, rdb;
    nn::ref::linear_backward(B, in, out, x, w, dy, rdx, rdw, rdb);
    auto step = [&] {
      Tensor tx = up(ctx(), x, {B, in}, "x"), tw = up(ctx(), w, {out, in}, "w"), tb = up(ctx(), b, {out}, "b"),
             tdy = up(ctx(), dy, {B, out}, "dy");
      Tensor y = zeros(ctx(), {B, out}, "y"), dx = zeros(ctx(), {B, in}, "dx"), dw = zeros(ctx(), {out, in}, "dw"),
             db = zeros(ctx(), {out}, "db");
      run(ctx(), [&](vk::Recorder& rec) {
        nn::linear_forward(rec, tx, tw, tb, y);
        nn::linear_backward(rec, tx, tw, tdy, dx, dw, db);
      });
      return std::vector<std::vector<float>>{y.download<float>(), dx.download<float>(), dw.download<float>(),
                                             db.download<float>()};
    };
    const auto a = step();
    expect_close(a[0], nn::ref::linear_forward(B, in, out, x, w, b), 1e-5, "y");
    expect_close(a[1], rdx, 1e-5, "dx");
    expect_close(a[2], rdw, 1e-5, "dw");
    expect_close(a[3], rdb, 1e-5, "db");
    const auto c = step();
    for (size_t i = 0; i < a.size(); ++i) expect_same_bits(("output " + std::to_string(i)).c_str(), a[i], c[i]);
  }
}

TEST_F(NnLayersTest, ElementwiseOpsAndMseLoss) {
  const int64_t n = 5000;
  const Vec a = randn_f32(n, 23, 1.0), b = randn_f32(n, 24, 1.0);
  Tensor ta = up(ctx(), a, {n}, "a"), tb = up(ctx(), b, {n}, "b");
  Tensor r = zeros(ctx(), {n}, "relu"), ar = zeros(ctx(), {n}, "add_relu"), s = zeros(ctx(), {n}, "add"),
         rb = zeros(ctx(), {n}, "relu_bwd"), acc = up(ctx(), b, {n}, "acc"), g = zeros(ctx(), {n}, "g"),
         loss = zeros(ctx(), {1}, "loss");
  run(ctx(), [&](vk::Recorder& rec) {
    nn::relu(rec, ta, r);
    nn::add_relu(rec, ta, tb, ar);
    nn::add(rec, ta, tb, s);
    nn::relu_backward(rec, tb, ta, rb);
    nn::accumulate(rec, ta, acc);
    nn::mse_loss(rec, ta, tb, 0.5f, g, loss);
  });
  const auto vr = r.download<float>(), var = ar.download<float>(), vs = s.download<float>(), vrb = rb.download<float>(),
             vacc = acc.download<float>(), vg = g.download<float>();
  double want_loss = 0;
  for (int64_t i = 0; i < n; ++i) {
    ASSERT_EQ(vr[i], float(std::max(a[i], 0.0)));
    ASSERT_EQ(var[i], std::max(float(a[i]) + float(b[i]), 0.0f));
    ASSERT_EQ(vs[i], float(a[i]) + float(b[i]));
    ASSERT_EQ(vrb[i], a[i] > 0 ? float(b[i]) : 0.0f);
    ASSERT_EQ(vacc[i], float(b[i]) + float(a[i]));
    ASSERT_NEAR(vg[i], 2 * 0.5 / n * (a[i] - b[i]), 1e-9);
    want_loss += 0.5 / n * (a[i] - b[i]) * (a[i] - b[i]);
  }
  EXPECT_NEAR(loss.download<float>()[0], want_loss, 1e-5 * want_loss);
}

}  // namespace
}  // namespace auface::test
