// The particle store: structure of arrays with a fixed capacity, reserved at
// creation. Particles are kept oldest first (births append, deaths compact in
// place), so the order is the order of identity.
#pragma once
#include <cstdint>
#include <vector>

#include "buffer.hpp"

namespace flame3d {

struct ParticleStore {
    // Per particle.
    // (Buffers: reserved, not written, beyond the live particles.)
    Buffer<double> x, y, z;    // position in the flame's frame
    Buffer<double> birth;      // time of birth, seconds
    Buffer<double> lifetime;   // T_p at birth
    Buffer<uint64_t> id;       // k: the draws of particle k are keyed by k
    // Scratch of a substep, per particle.
    Buffer<double> vx, vy, vz; // dP/dt at the current stage
    Buffer<double> sx, sy, sz; // positions at a Runge-Kutta stage
    Buffer<double> ax, ay, az; // RK4's weighted sum of stage velocities
    uint32_t count = 0;
    uint32_t capacity = 0;

    void reserve(uint32_t cap) {
        for (auto *v : {&x, &y, &z, &birth, &lifetime, &vx, &vy, &vz, &sx, &sy, &sz, &ax, &ay, &az}) v->resize(cap);
        id.resize(cap);
        capacity = cap;
        count = 0;
    }

    // Remove the particles dead at time t (age >= lifetime), keeping order.
    void remove_dead(double t) {
        uint32_t w = 0;
        for (uint32_t i = 0; i < count; ++i) {
            if (t - birth[i] >= lifetime[i]) continue;
            if (w != i) {
                x[w] = x[i]; y[w] = y[i]; z[w] = z[i];
                birth[w] = birth[i]; lifetime[w] = lifetime[i]; id[w] = id[i];
            }
            ++w;
        }
        count = w;
    }
};

}  // namespace flame3d
