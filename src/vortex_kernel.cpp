// The vortex sums (vortex_kernel.hpp): one body, plain C++ that GCC and Clang
// vectorise, compiled three times: for the baseline instruction set, and under
// target attributes for AVX2 and AVX-512, picked at run time. The body is
// internal and always inlined into each entry point, so no copy of it built
// for a wider instruction set can be the one another caller gets. Built with
// -fno-math-errno (sqrt then vectorises: its argument is never negative),
// -fno-trapping-math (the vectoriser may then compute both sides of a select;
// values are unchanged, only exception flags differ, which no one reads) and
// -ffp-contract=off (no fma: every instruction set rounds the same).
#include "vortex_kernel.hpp"

#include "cpu.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstddef>

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define FLAME_VORTEX_X86 1
#define FLAME_TARGET_AVX2 __attribute__((target("avx2")))
#define FLAME_TARGET_AVX512 __attribute__((target("avx512f")))
#else
#define FLAME_VORTEX_X86 0
#endif

#define FLAME_ALWAYS_INLINE inline __attribute__((always_inline))

// Clang honours this pragma as well as the flag (GCC has only the flag).
#if defined(__clang__)
#pragma clang fp contract(off)
#endif

namespace flame3d {

void VortexArrays::reserve(uint32_t capacity) {
    data_.resize(static_cast<size_t>(arrays) * capacity);
    capacity_ = capacity;
}

namespace {

VortexLanes lanes_of(double *base, size_t stride, uint32_t n) {
    double *a[VortexArrays::arrays];
    for (int k = 0; k < VortexArrays::arrays; ++k) a[k] = base + static_cast<size_t>(k) * stride;
    return {a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8], a[9], a[10], a[11], n};
}

}  // namespace

VortexLanes VortexArrays::lanes(uint32_t n) { return lanes_of(data_.data(), capacity_, n); }

VortexLanes VortexBlock::lanes(uint32_t n) { return lanes_of(&v[0][0], size, n); }

namespace {

// The term of a vortex at p: vortex_velocity()'s operations, in its order,
// with the profile's three cases as selects (every case computed, so that
// no lane branches; d is replaced by 1 where it is not used, so that no
// lane divides by 0).
FLAME_ALWAYS_INLINE void term_of(double cx, double cy, double cz, double ax, double ay, double az,
                                 double outer2, double core2, double core, double core_rate,
                                 double inv_width, double speed, double px, double py, double pz,
                                 double &tx, double &ty, double &tz) {
    const double rx = px - cx, ry = py - cy, rz = pz - cz;
    const double d2 = rx * rx + ry * ry + rz * rz;
    const double d = std::sqrt(d2);
    // std::min(std::max(q, 0.0), 1.0), as speed_over_distance writes it.
    const double q = (d - core) * inv_width;
    const double q0 = q < 0.0 ? 0.0 : q;
    const double u = 1.0 < q0 ? 1.0 : q0;
    // d = 0 only in the core, where ring_value is not used. The quotient
    // first: the division then overlaps the polynomial.
    const double ring_value = speed / (d > 0.0 ? d : 1.0) * sine_falloff(u);
    const double inside = d2 > core2 ? ring_value : core_rate;
    const double s = d2 >= outer2 ? 0.0 : inside;
    tx = s * (ay * rz - az * ry);
    ty = s * (az * rx - ax * rz);
    tz = s * (ax * ry - ay * rx);
}

// Every load unconditional, every choice a select of values: then the
// vectoriser if-converts the cases.
FLAME_ALWAYS_INLINE void term(const VortexLanes &v, uint32_t j, double px, double py, double pz,
                              double &tx, double &ty, double &tz) {
    term_of(v.cx[j], v.cy[j], v.cz[j], v.ax[j], v.ay[j], v.az[j], v.outer2[j], v.core2[j],
            v.core[j], v.core_rate[j], v.inv_width[j], v.speed[j], px, py, pz, tx, ty, tz);
}

FLAME_ALWAYS_INLINE void own_body(const OwnStates &o, uint32_t nv, const double *px,
                                  const double *py, const double *pz, double *wx, double *wy,
                                  double *wz) {
    constexpr uint32_t L = own_lanes;
    double x[L], y[L], z[L], sx[L], sy[L], sz[L];
    for (uint32_t l = 0; l < L; ++l) {
        x[l] = px[l]; y[l] = py[l]; z[l] = pz[l];
        sx[l] = wx[l]; sy[l] = wy[l]; sz[l] = wz[l];
    }
    for (uint32_t j = 0; j < nv; ++j) {
        const size_t e = size_t{j} * L;
        const double *cx = o.cx + e, *cy = o.cy + e, *cz = o.cz + e;
        const double *ax = o.ax + e, *ay = o.ay + e, *az = o.az + e;
        const double *radius = o.radius + e, *core = o.core + e, *speed = o.speed + e;
        for (uint32_t l = 0; l < L; ++l) {
            // The constants as VortexLanes::set() forms them.
            const double R = radius[l], rc = core[l], v = speed[l];
            double tx, ty, tz;
            term_of(cx[l], cy[l], cz[l], ax[l], ay[l], az[l], R * R, rc * rc, rc, v / rc,
                    1.0 / (R - rc), v, x[l], y[l], z[l], tx, ty, tz);
            sx[l] += tx;
            sy[l] += ty;
            sz[l] += tz;
        }
    }
    for (uint32_t l = 0; l < L; ++l) {
        wx[l] = sx[l]; wy[l] = sy[l]; wz[l] = sz[l];
    }
}

// Particles in chunks of L lanes (the last chunk padded with its first
// particle), each lane summing every vortex in order.
template <uint32_t L>
FLAME_ALWAYS_INLINE void sum_body(const VortexLanes &v, const double *x, const double *y,
                                  const double *z, uint32_t n, double *vx, double *vy, double *vz) {
    for (uint32_t b = 0; b < n; b += L) {
        const uint32_t m = std::min(L, n - b);
        double px[L], py[L], pz[L];
        for (uint32_t l = 0; l < L; ++l) {
            const uint32_t i = b + (l < m ? l : 0);
            px[l] = x[i];
            py[l] = y[i];
            pz[l] = z[i];
        }
        double wx[L] = {}, wy[L] = {}, wz[L] = {};
        for (uint32_t j = 0; j < v.n; ++j) {
            for (uint32_t l = 0; l < L; ++l) {
                double tx, ty, tz;
                term(v, j, px[l], py[l], pz[l], tx, ty, tz);
                wx[l] += tx;
                wy[l] += ty;
                wz[l] += tz;
            }
        }
        for (uint32_t l = 0; l < m; ++l) {
            vx[b + l] += wx[l];
            vy[b + l] += wy[l];
            vz[b + l] += wz[l];
        }
    }
}

// One particle: its vortices one by one, in order, those that hold it summed
// (a vortex with d2 >= R^2 adds an exact zero, which changes no sum: skipped,
// as the grid skips the vortices it does not list). Scalar on purpose: the
// grid lists about ten vortices a particle, one of which holds it.
template <bool Listed>
FLAME_ALWAYS_INLINE void accumulate_body(const VortexLanes &v, const uint32_t *list, uint32_t m,
                                         Vec3 x, Vec3 &w) {
    for (uint32_t q = 0; q < m; ++q) {
        const uint32_t j = Listed ? list[q] : q;
        const double rx = x.x - v.cx[j], ry = x.y - v.cy[j], rz = x.z - v.cz[j];
        if (rx * rx + ry * ry + rz * rz >= v.outer2[j]) continue;
        double tx, ty, tz;
        term(v, j, x.x, x.y, x.z, tx, ty, tz);
        w.x += tx;
        w.y += ty;
        w.z += tz;
    }
}

FLAME_ALWAYS_INLINE void accumulate_any(const VortexLanes &v, const uint32_t *list, uint32_t m,
                                        Vec3 x, Vec3 &w) {
    if (list) accumulate_body<true>(v, list, m, x, w);
    else accumulate_body<false>(v, list, m, x, w);
}

void sum_portable(const VortexLanes &v, const double *x, const double *y, const double *z,
                  uint32_t n, double *vx, double *vy, double *vz) {
    sum_body<4>(v, x, y, z, n, vx, vy, vz);
}
void accumulate_portable(const VortexLanes &v, const uint32_t *list, uint32_t m, Vec3 x, Vec3 &w) {
    accumulate_any(v, list, m, x, w);
}

void own_portable(const OwnStates &st, uint32_t nv, const double *px, const double *py,
                  const double *pz, double *wx, double *wy, double *wz) {
    own_body(st, nv, px, py, pz, wx, wy, wz);
}

#if FLAME_VORTEX_X86
FLAME_TARGET_AVX2 void own_avx2(const OwnStates &st, uint32_t nv, const double *px,
                                const double *py, const double *pz, double *wx, double *wy,
                                double *wz) {
    own_body(st, nv, px, py, pz, wx, wy, wz);
}
FLAME_TARGET_AVX512 void own_avx512(const OwnStates &st, uint32_t nv, const double *px,
                                    const double *py, const double *pz, double *wx, double *wy,
                                    double *wz) {
    own_body(st, nv, px, py, pz, wx, wy, wz);
}
FLAME_TARGET_AVX2 void sum_avx2(const VortexLanes &v, const double *x, const double *y,
                                const double *z, uint32_t n, double *vx, double *vy, double *vz) {
    sum_body<16>(v, x, y, z, n, vx, vy, vz);
}
FLAME_TARGET_AVX2 void accumulate_avx2(const VortexLanes &v, const uint32_t *list, uint32_t m,
                                       Vec3 x, Vec3 &w) {
    accumulate_any(v, list, m, x, w);
}
FLAME_TARGET_AVX512 void sum_avx512(const VortexLanes &v, const double *x, const double *y,
                                    const double *z, uint32_t n, double *vx, double *vy,
                                    double *vz) {
    sum_body<16>(v, x, y, z, n, vx, vy, vz);
}
FLAME_TARGET_AVX512 void accumulate_avx512(const VortexLanes &v, const uint32_t *list, uint32_t m,
                                           Vec3 x, Vec3 &w) {
    accumulate_any(v, list, m, x, w);
}
#endif

bool available(VortexKernel k) {
    switch (k) {
    case VortexKernel::portable: return true;
#if FLAME_VORTEX_X86
    case VortexKernel::avx2: return cpu_avx2();
    case VortexKernel::avx512: return cpu_avx512f();
#endif
    default: return false;
    }
}

VortexKernel best() {
    if (available(VortexKernel::avx512)) return VortexKernel::avx512;
    if (available(VortexKernel::avx2)) return VortexKernel::avx2;
    return VortexKernel::portable;
}

std::atomic<VortexKernel> &in_use() {
    static std::atomic<VortexKernel> k{best()};
    return k;
}

}  // namespace

void vortex_sum(const VortexLanes &v, const double *x, const double *y, const double *z, uint32_t n,
                double *vx, double *vy, double *vz) {
    switch (in_use().load(std::memory_order_relaxed)) {
#if FLAME_VORTEX_X86
    case VortexKernel::avx512: sum_avx512(v, x, y, z, n, vx, vy, vz); return;
    case VortexKernel::avx2: sum_avx2(v, x, y, z, n, vx, vy, vz); return;
#endif
    default: sum_portable(v, x, y, z, n, vx, vy, vz); return;
    }
}

void vortex_accumulate(const VortexLanes &v, const uint32_t *list, uint32_t m, Vec3 x, Vec3 &w) {
    switch (in_use().load(std::memory_order_relaxed)) {
#if FLAME_VORTEX_X86
    case VortexKernel::avx512: accumulate_avx512(v, list, m, x, w); return;
    case VortexKernel::avx2: accumulate_avx2(v, list, m, x, w); return;
#endif
    default: accumulate_portable(v, list, m, x, w); return;
    }
}

void vortex_accumulate_own(const OwnStates &st, uint32_t nv, const double *px,
                           const double *py, const double *pz, double *wx, double *wy, double *wz) {
    switch (in_use().load(std::memory_order_relaxed)) {
#if FLAME_VORTEX_X86
    case VortexKernel::avx512: own_avx512(st, nv, px, py, pz, wx, wy, wz); return;
    case VortexKernel::avx2: own_avx2(st, nv, px, py, pz, wx, wy, wz); return;
#endif
    default: own_portable(st, nv, px, py, pz, wx, wy, wz); return;
    }
}

bool vortex_kernel_available(VortexKernel k) { return available(k); }

void set_vortex_kernel(VortexKernel k) {
    if (k == VortexKernel::automatic || !available(k)) k = best();
    in_use().store(k, std::memory_order_relaxed);
}

VortexKernel vortex_kernel() { return in_use().load(std::memory_order_relaxed); }

const char *vortex_kernel_name() {
    switch (vortex_kernel()) {
    case VortexKernel::avx512: return "avx512";
    case VortexKernel::avx2: return "avx2";
    default: return "portable";
    }
}

}  // namespace flame3d
