// Push constants shared by the convolution kernels (engine/nn/conv.cpp ConvPush).
#ifndef AUFACE_CONV_PARAMS_GLSL
#define AUFACE_CONV_PARAMS_GLSL
layout(push_constant) uniform ConvP {
  uint N, Cin, H, W, Cout, OH, OW;
  uint KH, KW, S, PAD;
  uint KK, CKK;                    // KH*KW, Cin*KH*KW
  float inv_kk, inv_kw, inv_ow, inv_w;  // reciprocals for fdiv()
  uint n_begin, n_per_split;       // conv_wgrad: images of this split
} p;
#endif
