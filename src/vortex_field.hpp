// The vortex field (MODEL.md section 2, paper 2.1 and 2.3): random vortices
// that are born, grow, decline and are reborn, plus fixed ones.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "scene.hpp"
#include "memory.hpp"
#include "vec3.hpp"

namespace flame3d {

// A vortex at one instant: what the velocity needs.
struct VortexState {
    Vec3 centre;
    Vec3 axis;
    double radius;  // R(t)
    double core;    // r_c
    double speed;   // v(t), the peak speed at r_c
};

// 1 - sin(pi/2 u) for u in [0, 1]: how the speed falls from the core (u = 0)
// to the rim (u = 1). Two minimax polynomials of degree 6 in u^2 (fitted by
// Chebyshev interpolation, approximation error below 4e-18), evaluated
// branch-free so that a loop over particles vectorises (vortex_kernel.cpp):
//   u <= 1/2: 1 - u S(u^2),  S(t) ~ sin(pi/2 sqrt t) / sqrt t
//   u >  1/2: w^2 C(w^2),    C(t) ~ (1 - cos(pi/2 sqrt t)) / t, w = 1 - u
//             (exact), since 1 - sin(pi/2 u) = 1 - cos(pi/2 w).
// The second form has no cancellation near the rim, where 1 - std::sin(...)
// keeps no correct digit. Against 1 - sin computed in quad precision (a
// sweep of 9e7 points, tests/test_vortex.cpp repeats 2e6 of them): at most
// 2.7 ulp of the result, relative error <= 5.1e-16, absolute <= 1.5e-16;
// it differs from 1 - std::sin(pi/2 u) by at most 2.3e-16 (2^-52).
// Plain multiplications and additions (no fma): the same bits from scalar
// and vector code.
inline double sine_falloff(double u) {
    // w = u <= 1/2 ? u : 1 - u, written as a minimum (1 - u > u for u < 1/2,
    // exact and below u above): a comparison other than the final choice's,
    // so that the compiler does not split the code into two paths and can
    // still vectorise it.
    const double r = 1.0 - u;
    const double w = r < u ? r : u;
    const double t = w * w;
    // One Horner chain whose coefficients are chosen per case: S's or C's.
    const bool upper = u > 0.5;
    double p = upper ? 6.329396344967424e-09 : 5.633933781537854e-08;
    p = p * t + (upper ? -4.710678405505227e-07 : -3.59864335298231e-06);
    p = p * t + (upper ? 2.5202039028029178e-05 : 0.0001604411507421909);
    p = p * t + (upper ? -0.0009192602745468447 : -0.004681754132340976);
    p = p * t + (upper ? 0.020863480763340773 : 0.07969262624604301);
    p = p * t + (upper ? -0.2536695079010478 : -0.6459640975062443);
    p = p * t + (upper ? 1.2337005501361697 : 1.5707963267948966);
    // 1 - w S or 0 + t C: both rounded as 1 - w S and t C alone would be.
    return (upper ? 0.0 : 1.0) + (upper ? t : -w) * p;
}

// The speed profile v(d) / d, so that w = (v(d)/d) a x r needs no division by
// a vanishing d: inside the core it is the rigid rotation v_peak / r_c.
//   v(d) = v_peak d / r_c                                  d <= r_c
//   v(d) = v_peak (1 - sin(pi/2 (d - r_c) / (R - r_c)))    r_c < d < R
//   v(d) = 0                                               d >= R
// Paper 2.1 prints "(d < R < const)" and theta = pi/2 (R - d)/R; read with
// Fig. 1 as MODEL.md section 2 explains: peak at the core, zero at the rim.
// The scalar reference: the simulation sums with vortex_kernel.hpp, which
// does the same operations in the same order (u clamped to [0, 1]: rounding
// may put sqrt(d2) a hair outside [r_c, R]).
inline double speed_over_distance(double d2, double R, double rc, double v_peak) {
    if (d2 >= R * R) return 0.0;
    if (d2 <= rc * rc) return v_peak / rc;
    const double d = std::sqrt(d2);
    const double u = std::min(std::max((d - rc) * (1.0 / (R - rc)), 0.0), 1.0);
    return v_peak / d * sine_falloff(u);
}

// w(x): tangent to the vortex's sphere through x, in its sense of rotation
// (paper Fig. 7); zero on the axis and beyond R.
inline Vec3 vortex_velocity(const VortexState &v, Vec3 x) {
    const Vec3 r = x - v.centre;
    const double s = speed_over_distance(dot(r, r), v.radius, v.core, v.speed);
    return s * cross(v.axis, r);
}

// One generation of a random vortex (or a fixed vortex: lifetime infinite).
struct Vortex {
    Vec3 centre;
    Vec3 axis;
    double radius0;   // R(0)
    double core;      // r_c, fixed at birth
    double speed0;    // v(0)
    double birth;     // time of birth, seconds
    double lifetime;  // T

    // The state at time t: R(t) = R(0)(1 + age/T), v(t) = v(0)(1 - age/T)
    // (paper 2.1 (2), (3)). Outside its life, the vortex moves nothing.
    VortexState at(double t) const {
        const double age = t - birth;
        if (!(age >= 0.0 && age < lifetime)) return {centre, axis, radius0, core, 0.0};
        const double f = age / lifetime;
        return {centre, axis, radius0 * (1.0 + f), core, speed0 * (1.0 - f)};
    }
};

class VortexField {
public:
    // The first generation at time t0, spread over its lifetimes so that the
    // field is statistically steady from the start. Allocates.
    void reset(const Scene &scene, uint64_t seed, double t0);
    // Change the number of random vortices at time t: new slots start as a
    // first generation, slots beyond count are removed. Allocates.
    void resize(const Scene &scene, uint64_t seed, double t, uint32_t count);
    // Rebirth every vortex whose life ended by time t (at its exact time, with
    // fresh draws from the current parameters). After this, states at any time
    // in [t_prev, t] are available when each vortex lives longer than t - t_prev.
    void advance_to(const Scene &scene, uint64_t seed, double t);
    // Which vortices states_at() gives and how (the effects of the scene).
    struct Selection {
        bool fixed = true;          // the fixed vortices, speeds times fixed_scale
        bool random = true;         // the random vortices
        double fixed_scale = 1.0;
        bool drift = false;         // random centres carried up at drift units/s
        double drift_speed = 0.0;
    };
    // The states at time t of the selected vortices, fixed first, then slots
    // in order; returns how many. out must have room for size(). Allocates
    // nothing.
    uint32_t states_at(double t, const Selection &sel, VortexState *out) const;
    // Element i of what states_at(t, sel, ...) gives, alone.
    VortexState state_at(uint32_t i, double t, const Selection &sel) const;
    // For each vortex states_at() gives, in the same order, a box holding its
    // sphere at every time of [t0, t1]: growth, drift and a rebirth inside
    // the interval included. Returns how many.
    uint32_t bounds_over(double t0, double t1, const Selection &sel, Box *out) const;
    // All vortices as they are, for tests.
    uint32_t states_at(double t, VortexState *out) const { return states_at(t, Selection(), out); }

    uint32_t size() const { return static_cast<uint32_t>(fixed_.size() + slots_.size()); }
    uint32_t random_count() const { return static_cast<uint32_t>(slots_.size()); }

    struct Slot {
        Vortex current;
        Vortex previous;   // the generation before current, for times just before its birth
        uint32_t rebirth;  // r: current is the r-th generation of this slot
    };
    const Vector<Slot> &slots() const { return slots_; }

    // The r-th generation of slot j born at time birth (r = 0: the first
    // generation, whose birth is drawn before t0). Pure function of its keys.
    static Vortex draw_generation(const Scene &scene, uint64_t seed, uint32_t j, uint32_t r,
                                  double birth);

private:
    Vector<Vortex> fixed_;
    Vector<Slot> slots_;
};

// Inline: the newborns of a substep call it once a vortex a particle.
inline VortexState VortexField::state_at(uint32_t i, double t, const Selection &sel) const {
    const uint32_t nf = sel.fixed ? static_cast<uint32_t>(fixed_.size()) : 0;
    if (i < nf) {
        const Vortex &v = fixed_[i];
        return {v.centre, v.axis, v.radius0, v.core, v.speed0 * sel.fixed_scale};
    }
    const Slot &s = slots_[i - nf];
    const Vortex &v = t >= s.current.birth ? s.current : s.previous;
    VortexState st = v.at(t);
    // Vortex drift (a rule of the 1993 method the paper leaves out): the
    // centre rises with the updraft, c(t) = c(birth) + drift age U.
    if (sel.drift) st.centre.y += sel.drift_speed * (t - v.birth);
    return st;
}

// The sum of w(x) over states[0..n), in order (the vortex force F_s).
inline Vec3 field_velocity(const VortexState *states, uint32_t n, Vec3 x) {
    Vec3 w;
    for (uint32_t i = 0; i < n; ++i) w += vortex_velocity(states[i], x);
    return w;
}

}  // namespace flame3d
