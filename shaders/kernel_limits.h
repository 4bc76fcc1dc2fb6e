// Kernel limits that the shaders size their arrays by and the host checks before a dispatch.
// One file included by both (glslang and the engine's C++), so the two cannot drift apart:
// keep it to #defines that are valid GLSL and C++ alike.
#ifndef AUFACE_KERNEL_LIMITS_H
#define AUFACE_KERNEL_LIMITS_H

// AUs per model: assemble.comp unrolls its loops over K (a specialisation constant) and
// au_corr_loss.comp keeps one gradient per AU in registers.
#define AUFACE_MAX_AUS 64u

// assemble.comp's shared a_mk table (alpha_k eta_km for IB images, M x ceil(K / 4) vec4 per
// image) in vec4: 512 per image at IB = 1, 320 per image at IB = 4.
#define AUFACE_ASSEMBLE_AMK_VEC4(IB) (256u * (IB) + 256u)

// project_bwd_reduce.comp's vertex chunks per image (one workgroup of 64 each, at most 64
// vertices per invocation), their length (a multiple of 64), the partials per reduction (one
// per invocation of every chunk), and the per-image partial sums: for each of the 11 reductions (the 9 entries of sum_v gp s^T, then sum_v gx and sum_v gy)
// one per invocation of every chunk (ops::make_project_scratch sizes the buffer with it).
#define AUFACE_PROJECT_CHUNKS(V) (((V) + 4095u) / 4096u)
#define AUFACE_PROJECT_CHUNK(V) (64u * (((V) + 64u * AUFACE_PROJECT_CHUNKS(V) - 1u) / (64u * AUFACE_PROJECT_CHUNKS(V))))
#define AUFACE_PROJECT_PARTS(V) (64u * AUFACE_PROJECT_CHUNKS(V))
#define AUFACE_PROJECT_SCRATCH_PER_IMAGE(V) (11u * AUFACE_PROJECT_PARTS(V))

#endif
