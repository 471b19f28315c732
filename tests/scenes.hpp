// Scenes for the internal tests: start from nothing and add one effect.
#pragma once
#include "scene.hpp"

namespace flame3d::test {

// No vortices, no buoyancy, no interaction; a point emitter at the origin
// that emits particle 0 at t = 0 and the next one 1000 s later.
inline Scene quiet_scene() {
    Scene s;
    s.name = "test";
    Params &p = s.params;
    p[FLAME_PARAM_VORTEX_COUNT] = 0;
    p[FLAME_PARAM_BUOYANCY_K] = 0;
    p[FLAME_PARAM_INTERACTION_K] = 0;
    p[FLAME_PARAM_EMIT_SIZE] = 0;
    p[FLAME_PARAM_EMIT_RATE] = 1e-3;
    p[FLAME_PARAM_PARTICLE_LIFETIME] = 100;
    p[FLAME_PARAM_PARTICLE_LIFETIME_JITTER] = 0;
    p[FLAME_PARAM_TEMPERATURE_CURVE] = 0;
    p[FLAME_PARAM_SIM_INTEGRATOR] = 0;  // the paper's Euler: the closed forms are its
    s.emitters[0].centre = {0, 0, 0};
    s.vortex_region = {{-1, -1, -1}, {1, 1, 1}};
    s.camera = {{0, 0, 5}, {0, 0, 0}, {0, 1, 0}, 40, 0.1, 100};
    return s;
}

}  // namespace flame3d::test
