// Pooling geometry (engine/nn/pool.cpp PoolPush). NCHW; planes = N*C.
#ifndef AUFACE_POOL_PARAMS_GLSL
#define AUFACE_POOL_PARAMS_GLSL
layout(push_constant) uniform PoolP { uint planes, H, W, OH, OW, K, S, PAD; } p;
#endif
