#pragma once
// CNN layers on Vulkan: convolution, batch/group normalisation (+ fused relu), relu and
// residual add, max and global-average pooling, linear, and a regression loss. Activations
// are NCHW f32, convolution weights OIHW (PyTorch's layouts, so torchvision weights load
// as they are). Each op records into a Recorder; every backward op OVERWRITES the
// gradients it produces (callers add contributions with accumulate()). All sums run in a
// fixed order: two runs give bit-identical results. ref:: holds double-precision CPU
// references of every op, used by the tests. One file per layer family: conv, norm,
// elementwise, pool, linear (with the MSE loss); this header includes them all.
#include "nn/conv.h"
#include "nn/elementwise.h"
#include "nn/linear.h"
#include "nn/norm.h"
#include "nn/pool.h"
