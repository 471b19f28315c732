// The interaction ("diffusion") force of paper 2.2 (2), Fig. 5:
//   F_r(n) = k_r sum over m != n of (P_n - P_m) / |P_n - P_m|
// The paper prints a leading minus (an attraction); the abstract calls the
// effect diffusion, so k_r is signed: > 0 spreads. Pairs closer than eps add
// nothing, so coincident particles are a normal case, never a NaN.
#pragma once
#include <cstdint>
#include <vector>

#include "buffer.hpp"
#include "interaction_kernel.hpp"
#include "tasks.hpp"

namespace flame3d {

// Add k * sum of unit vectors to (vx, vy, vz)[0..n) by the exact all-pairs sum,
// O(n^2), in the order m = 0 .. n-1 for every n. In double: the reference.
void add_interaction_exact(const double *x, const double *y, const double *z, uint32_t n,
                           double k, double eps, double *vx, double *vy, double *vz);

// Positions in a FloatFrame, hi and lo parts, for the kernel. Here rather
// than in interaction_kernel.hpp, which the AVX-512 unit includes: that one
// must instantiate nothing (see interaction_avx512.cpp).
struct FloatCloud {
    Buffer<float> x, y, z, xl, yl, zl;  // written before read: reserved only

    void resize(uint32_t n) {
        for (auto *v : {&x, &y, &z, &xl, &yl, &zl}) v->resize(n);
    }
    void set(uint32_t j, const FloatFrame &f, double px, double py, double pz) {
        f.split(px, 0, &x[j], &xl[j]);
        f.split(py, 1, &y[j], &yl[j]);
        f.split(pz, 2, &z[j], &zl[j]);
    }
    // [b, b + n), with weights w (null: 1).
    FloatPoints points(uint32_t b, uint32_t n, const float *w = nullptr) const {
        return {x.data() + b, y.data() + b, z.data() + b, xl.data() + b, yl.data() + b,
                zl.data() + b, w, n};
    }
};

// The same sum by the float kernel (interaction_kernel.hpp), in parallel over
// the targets: relative error ~1e-7 against the reference, bit for bit the
// same for any thread count.
class ExactInteraction {
public:
    // Float positions for n particles. Allocates.
    void reserve(uint32_t n);
    // n <= the reserved count. Allocates nothing.
    void add(const double *x, const double *y, const double *z, uint32_t n, double k, double eps,
             double *vx, double *vy, double *vz, const TaskSystem &tasks);

private:
    FloatCloud f_;
};

}  // namespace flame3d
