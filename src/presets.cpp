#include "presets.hpp"

#include <cmath>
#include <cstring>
#include <vector>

namespace flame3d {

void add_updraft_ring(Scene &scene, double y, double ring, int n, double R, double rc, double v) {
    for (int i = 0; i < n; ++i) {
        const double phi = 2.0 * M_PI * i / n;
        const double c = std::cos(phi), s = std::sin(phi);
        // With centre (ring c, y, ring s), the axis (s, 0, -c) turns the flow
        // at the ring's centre to +y: a x r = (s,0,-c) x (-ring c, 0, -ring s).
        scene.fixed.push_back({{ring * c, y, ring * s}, {s, 0.0, -c}, R, rc, v});
    }
}

namespace {

using P = flame_param;

// The candle of paper Fig. 14: 80 particles on average, 10 polygons each,
// particles living 10 steps of 1/24 s. A small emitter, a few small random
// vortices for the flicker, and an updraft ring above the flame whose flow
// reaches the wick: the particles leave the base fast (a narrow, dim base)
// and are drawn together into a tip.
Scene candle() {
    Scene s;
    s.name = "candle";
    s.params = Params();  // the parameter defaults are the candle's
    s.emitters[0].centre = {0.0, 0.0, 0.0};
    s.vortex_region = {{-0.25, 0.1, -0.25}, {0.25, 1.2, 0.25}};
    s.vortex_axes = AxisMode::sphere;
    add_updraft_ring(s, 0.9, 0.3, 8, 1.0, 0.2, 1.2);
    s.camera = {{0.0, 0.45, 2.2}, {0.0, 0.45, 0.0}, {0.0, 1.0, 0.0}, 30.0, 0.1, 100.0};
    s.length_scale = 1.0;
    return s;
}

// The bonfire of paper Fig. 13: 200 particles on average, a wide emitter,
// larger and faster random vortices, and an updraft ring wider than the
// emitter, so that the whole fire is drawn in and up into tongues.
Scene bonfire() {
    Scene s;
    s.name = "bonfire";
    Params &p = s.params;
    p[P::FLAME_PARAM_EMIT_RATE] = 480.0;  // 20 per step: 200 alive for 10 steps
    p[P::FLAME_PARAM_EMIT_GRID] = 5.0;
    p[P::FLAME_PARAM_EMIT_SIZE] = 1.0;
    p[P::FLAME_PARAM_BUOYANCY_K] = 4.0;
    p[P::FLAME_PARAM_INTERACTION_K] = 0.0015;
    p[P::FLAME_PARAM_PARTICLE_LIFETIME_JITTER] = 0.6;
    p[P::FLAME_PARAM_VORTEX_COUNT] = 12.0;
    p[P::FLAME_PARAM_VORTEX_RADIUS_MIN] = 0.3;
    p[P::FLAME_PARAM_VORTEX_RADIUS_MAX] = 0.6;
    p[P::FLAME_PARAM_VORTEX_SPEED_MIN] = 1.0;
    p[P::FLAME_PARAM_VORTEX_SPEED_MAX] = 3.0;
    p[P::FLAME_PARAM_COLOR_R] = 0.6;
    p[P::FLAME_PARAM_COLOR_G] = 0.22;
    p[P::FLAME_PARAM_COLOR_B] = 0.06;
    p[P::FLAME_PARAM_RENDER_RADIUS] = 0.18;
    s.emitters[0].centre = {0.0, 0.0, 0.0};
    s.vortex_region = {{-0.9, 0.1, -0.9}, {0.9, 2.2, 0.9}};
    s.vortex_axes = AxisMode::sphere;
    add_updraft_ring(s, 1.4, 1.0, 12, 1.7, 0.4, 1.8);
    s.camera = {{0.0, 1.1, 6.0}, {0.0, 1.1, 0.0}, {0.0, 1.0, 0.0}, 35.0, 0.1, 100.0};
    s.length_scale = 2.0;
    return s;
}

const std::vector<Scene> &all() {
    static const std::vector<Scene> presets = {candle(), bonfire()};
    return presets;
}

}  // namespace

int preset_count() { return static_cast<int>(all().size()); }

const char *preset_name(int index) {
    if (index < 0 || index >= preset_count()) return nullptr;
    return all()[static_cast<size_t>(index)].name.c_str();
}

const Scene *preset_find(const char *name) {
    for (const Scene &s : all())
        if (s.name == name) return &s;
    return nullptr;
}

}  // namespace flame3d
