// The vortex force F_s summed fast (issue 7): the vortex states of one instant
// as structure of arrays, with what speed_over_distance needs of each vortex
// computed once, and loops over particles (or over a particle's vortices)
// written for the vectoriser: the profile's branches become selects, the sine
// is sine_falloff's polynomial.
//
// Each particle's velocity is the sum of its vortices' terms in vortex order,
// starting from 0, exactly as field_velocity() sums (an exact zero, beyond a
// rim, may be skipped: it changes no sum): the same bits whichever loop
// computes it (a lane of vortex_sum, vortex_accumulate), however the
// particles are split into ranges, and for every instruction set below, since
// the kernels use IEEE +, -, *, / and sqrt only, with no contraction into fma
// (the file is built with -ffp-contract=off). They also match the scalar
// reference vortex_velocity() bit for bit where the compiler does not
// contract that header code (x86-64 without -mfma: every build here).
#pragma once
#include <cstdint>
#include <vector>

#include "buffer.hpp"
#include "vec3.hpp"
#include "vortex_field.hpp"

namespace flame3d {

// Vortex states as arrays, one entry a vortex.
struct VortexLanes {
    double *cx, *cy, *cz;  // centre
    double *ax, *ay, *az;  // unit axis
    double *outer2;        // R^2: at or beyond it, nothing
    double *core2;         // r_c^2: at or inside it, the rigid rotation
    double *core;          // r_c
    double *core_rate;     // v_peak / r_c
    double *inv_width;     // 1 / (R - r_c)
    double *speed;         // v_peak
    uint32_t n;

    // Entry i from a state: the constants as speed_over_distance forms them.
    void set(uint32_t i, const VortexState &s) const {
        cx[i] = s.centre.x; cy[i] = s.centre.y; cz[i] = s.centre.z;
        ax[i] = s.axis.x; ay[i] = s.axis.y; az[i] = s.axis.z;
        outer2[i] = s.radius * s.radius;
        core2[i] = s.core * s.core;
        core[i] = s.core;
        core_rate[i] = s.speed / s.core;
        inv_width[i] = 1.0 / (s.radius - s.core);
        speed[i] = s.speed;
    }
};

// Storage for up to a reserved number of vortices. reserve() allocates;
// nothing else does.
class VortexArrays {
public:
    static constexpr int arrays = 12;
    void reserve(uint32_t capacity);
    uint32_t capacity() const { return capacity_; }
    // A view of the first n entries (n <= capacity()).
    VortexLanes lanes(uint32_t n);

private:
    Buffer<double> data_;  // entries [0, n) written before a view of n is read
    uint32_t capacity_ = 0;
};

// A fixed block on the stack, for a particle's own vortex states.
struct VortexBlock {
    static constexpr uint32_t size = 64;
    double v[VortexArrays::arrays][size];
    VortexLanes lanes(uint32_t n);
};

// vx[i] += the sum over the vortices of w(x_i), in vortex order, for i in
// [0, n): each particle a lane.
void vortex_sum(const VortexLanes &v, const double *x, const double *y, const double *z, uint32_t n,
                double *vx, double *vy, double *vz);
// w += the terms at x of vortices list[0 .. m) (list null: 0 .. m), in that
// order, one by one; those beyond their rim (exact zeros) are skipped.
void vortex_accumulate(const VortexLanes &v, const uint32_t *list, uint32_t m, Vec3 x, Vec3 &w);

// Particles that each see the vortices at their own time (the newborns of a
// substep), own_lanes of them at once: OwnStates holds a block of vortices,
// entry [j * own_lanes + l] vortex j at lane l's time.
constexpr uint32_t own_lanes = 8;
struct OwnStates {
    static constexpr uint32_t block = 16;  // vortices
    double cx[block * own_lanes], cy[block * own_lanes], cz[block * own_lanes];
    double ax[block * own_lanes], ay[block * own_lanes], az[block * own_lanes];
    double radius[block * own_lanes], core[block * own_lanes], speed[block * own_lanes];
    void set(uint32_t j, uint32_t l, const VortexState &s) {
        const uint32_t e = j * own_lanes + l;
        cx[e] = s.centre.x; cy[e] = s.centre.y; cz[e] = s.centre.z;
        ax[e] = s.axis.x; ay[e] = s.axis.y; az[e] = s.axis.z;
        radius[e] = s.radius; core[e] = s.core; speed[e] = s.speed;
    }
};
// w[l] += lane l's terms of vortices 0 .. nv of the block (nv <= block), in
// order; each vortex's constants formed in the lane as VortexLanes::set()
// forms them.
void vortex_accumulate_own(const OwnStates &states, uint32_t nv, const double *px,
                           const double *py, const double *pz, double *wx, double *wy, double *wz);

// Which instruction set the sums use. automatic: the widest the CPU has.
// All give the same bits (see above); the choice is speed only.
enum class VortexKernel { automatic, portable, avx2, avx512 };
// For tests and benchmarks. A kernel the CPU lacks falls back to the best
// it has.
void set_vortex_kernel(VortexKernel k);
VortexKernel vortex_kernel();  // the one in use, never automatic
const char *vortex_kernel_name();
bool vortex_kernel_available(VortexKernel k);

}  // namespace flame3d
