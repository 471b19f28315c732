// The simulation (MODEL.md sections 1 to 3): a vortex field and particles that
// it, buoyancy and their interaction move, in continuous time with substeps.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "emitter.hpp"
#include "particles.hpp"
#include "scene.hpp"
#include "vortex_field.hpp"

namespace flame3d {

class Simulation {
public:
    // Everything is reserved here; step() allocates nothing afterwards.
    // Throws std::bad_alloc.
    Simulation(const Scene &scene, uint64_t seed, uint32_t capacity);

    // Back to t = 0: no particles, the first vortex generation redrawn.
    void reset();
    // Advance by dt >= 0 (finite) in equal substeps of at most max_substep().
    void step(double dt);
    // The longest substep: sim.max_substep, and no longer than the shortest
    // vortex lifetime so that a vortex is reborn at most once in a substep.
    double max_substep() const;

    // Store a value param_check() accepted. May allocate (vortex.count).
    void set_param(int id, double value);

    const Scene &scene() const { return scene_; }
    const ParticleStore &particles() const { return particles_; }
    const VortexField &field() const { return field_; }
    uint64_t seed() const { return seed_; }
    double time() const { return time_; }
    uint64_t substeps() const { return substeps_; }
    uint64_t emitted() const { return emitted_; }
    uint64_t dropped() const { return dropped_; }

    // A hash of the whole state (flame_state_hash).
    uint64_t state_hash() const;

    // e(t) of live particle i now.
    double temperature_of(uint32_t i) const;
    // The coincidence distance of the interaction: tiny against the scene.
    double coincidence_distance() const { return 1e-9 * scene_.length_scale; }

private:
    void substep(double t0, double t1);
    void emit(double t1);
    void add_vortex_velocity(double t0, uint32_t first_newborn);

    Scene scene_;
    uint64_t seed_;
    VortexField field_;
    Emitter emitter_;
    ParticleStore particles_;
    std::vector<VortexState> states_;  // scratch, room for every vortex
    double time_ = 0.0;
    uint64_t substeps_ = 0, emitted_ = 0, dropped_ = 0;
};

}  // namespace flame3d
