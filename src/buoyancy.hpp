// The virtual temperature and the buoyancy it drives (paper 2.2 (2), Fig. 6).
#pragma once
#include <cstdint>

namespace flame3d {

enum TemperatureCurve { temperature_paper = 0, temperature_fade = 1 };

// exp(x), the library's own (src/buoyancy.cpp): 2^k e^r with k = round(x /
// ln 2) and r = x - k ln 2 (ln 2 in two parts, Cody and Waite: k ln2_hi is
// exact), e^r by its Taylor series to r^13 (|r| <= ln 2 / 2: the rest is
// below 5e-18), by Horner, no fused multiply-add; within 2 ulp of the true
// value (test_model_exp). The buoyancy's vector loop does the same
// operations and gets the same bits, on every machine (a C library's exp
// differs between versions). Outside [-708, 709], and for NaN, the C
// library's.
double model_exp(double x);

// e(t) for a particle of age t and lifetime T.
//   paper: e_max exp(t/T - 1): from e_max/e at birth to e_max at death. The
//          paper notes (4.1) that particles vanishing this hot look unnatural.
//   fade:  the paper's curve times (1 - (t/T)^4): the same rise through most
//          of the life, then continuously down to 0 at death.
// The temperature is defined over the life only: an RK stage past a death
// inside the substep sees the temperature at death.
// (src/buoyancy.cpp, built without fma, as its vector loop.)
double temperature(int curve, double e_max, double age, double T);

// F_a = k_a e(t) U: the vertical velocity buoyancy gives (U = +y).
inline double buoyancy_velocity(double k_a, double e) { return k_a * e; }

// vy[i] += buoyancy_velocity(k_a, temperature(curve, e_max, t - birth[i],
// lifetime[i])) for i in [b, e), all at one time t: eight at a time in
// AVX-512 where the CPU has it, bit for bit the scalar (src/buoyancy.cpp).
void add_buoyancy(int curve, double e_max, double k_a, double t, const double *birth,
                  const double *lifetime, double *vy, uint32_t b, uint32_t e);
// The same for newborns, each at its own time birth + c (t1 - birth) (a
// stage's newborn_time).
void add_newborn_buoyancy(int curve, double e_max, double k_a, double c, double t1,
                          const double *birth, const double *lifetime, double *vy, uint32_t b,
                          uint32_t e);
// Whether add_buoyancy takes the vector path on this CPU (for its test).
bool vector_buoyancy();

}  // namespace flame3d
