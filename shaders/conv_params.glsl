// Push constants shared by the convolution kernels (engine/nn/layers.cpp ConvPush).
// The batch is folded into the GEMM's pixel dimension (columns (n, pixel) for conv_fwd and
// conv_dgrad, depth (n, pixel) for conv_wgrad) so that small feature maps still fill 64-wide
// tiles; `n_per_z` images per z-slice keep every folded index below fdiv()'s 2^21.
#ifndef AUFACE_CONV_PARAMS_GLSL
#define AUFACE_CONV_PARAMS_GLSL
layout(push_constant) uniform ConvP {
  uint N, Cin, H, W, Cout, OH, OW;
  uint KH, KW, S, PAD;
  uint KK, CKK;                         // KH*KW, Cin*KH*KW
  float inv_kk, inv_kw, inv_ow, inv_w;  // reciprocals for fdiv()
  float inv_p, inv_hw;                  // 1 / (OH*OW), 1 / (H*W)
  uint n_per_z;                         // images per z-slice (conv_wgrad: per split)
} p;
#endif
