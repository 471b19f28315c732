// The particle store: structure of arrays with a fixed capacity, reserved at
// creation. Particles are kept oldest first (births append, deaths compact in
// place), so the order is the order of identity.
#pragma once
#include <cstdint>
#include <vector>

namespace flame3d {

struct ParticleStore {
    // Per particle.
    std::vector<double> x, y, z;    // position in the flame's frame
    std::vector<double> birth;      // time of birth, seconds
    std::vector<double> lifetime;   // T_p at birth
    std::vector<uint64_t> id;       // k: the draws of particle k are keyed by k
    // Scratch of a substep, per particle.
    std::vector<double> vx, vy, vz; // dP/dt at the current stage
    std::vector<double> sx, sy, sz; // positions at a Runge-Kutta stage
    std::vector<double> ax, ay, az; // RK4's weighted sum of stage velocities
    uint32_t count = 0;
    uint32_t capacity = 0;

    void reserve(uint32_t cap) {
        for (auto *v : {&x, &y, &z, &birth, &lifetime, &vx, &vy, &vz, &sx, &sy, &sz, &ax, &ay, &az}) v->assign(cap, 0.0);
        id.assign(cap, 0);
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
