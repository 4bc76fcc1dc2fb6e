// The optimiser's device-side state (engine/nn/optim.h OptimState), one small buffer the
// host reads after each step. The step counter lives here so that a recorded step can be
// resubmitted unchanged and a skipped step does not advance the bias correction.
#ifndef AUFACE_OPTIM_PARAMS_GLSL
#define AUFACE_OPTIM_PARAMS_GLSL
struct OptimState {
  uint step;        // successful steps so far
  uint skipped;     // steps skipped for a non-finite gradient
  uint ok;          // this step's gradient was finite
  uint clipped;     // steps whose gradient was scaled down
  float grad_norm;  // this step's global gradient norm (before clipping)
  float scale;      // this step's clipping factor
  float c1, c2;     // bias corrections 1 - beta^step
  float lr;         // learning rate (the host may rewrite it between steps)
  float pad0, pad1, pad2;
};
#endif
