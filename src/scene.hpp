// A validated scene: the parameters plus what scalar parameters cannot hold
// (the emitters, the vortex region, the fixed vortices, the camera, the
// effects). The presets are scenes, loaded from scenes/*.toml.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "color.hpp"
#include "memory.hpp"
#include "params.hpp"
#include "vec3.hpp"

namespace flame3d {

// A vortex that never ages, grows or declines (paper 2.3 (1): the updraft).
struct FixedVortex {
    Vec3 centre;
    Vec3 axis;      // unit; rotation by the right-hand rule
    double radius;  // outer radius R
    double core;    // core radius r_c, 0 < r_c < R
    double speed;   // peak speed v_peak at r_c, units/s
};

// How the axes of random vortices are drawn.
enum class AxisMode {
    sphere,      // uniform on the unit sphere (the 3D extension, paper 2.3)
    horizontal,  // uniform on the horizontal circle
    view,        // +z or -z: the 2D flame of the 1993 method, motion in the xy plane
};

// Where an emitter puts its particles (paper Fig. 9 is the grid).
enum class EmitterShape {
    grid,   // N x N points on a horizontal square of side size, jittered in their cells
    point,  // all at the centre
    disk,   // uniform on a horizontal disk of diameter size
    line,   // N points along x over a length size, jittered in their cells
    box,    // uniform in a cube of side size
};

struct EmitterSpec {
    EmitterShape shape = EmitterShape::grid;
    Vec3 centre;
    // Emitter 0 takes these four from the parameters emit.size, emit.rate,
    // emit.grid and emit.jitter; further emitters keep their own.
    double size = 0.0;
    double rate = 0.0;
    double grid = 1.0;
    double jitter = 0.0;
};

struct Box {
    Vec3 lo, hi;
};

struct CameraSpec {
    Vec3 eye{0.0, 0.5, 3.0}, target{0.0, 0.5, 0.0}, up{0.0, 1.0, 0.0};
    double fov_y_degrees = 30.0, z_near = 0.1, z_far = 100.0;
};

struct Scene {
    String name;
    Params params;
    uint32_t effects = FLAME_EFFECT_RANDOM_VORTICES | FLAME_EFFECT_FIXED_VORTICES |
                       FLAME_EFFECT_INTERACTION | FLAME_EFFECT_BUOYANCY;
    Vector<EmitterSpec> emitters = Vector<EmitterSpec>(1);  // at least one
    Box vortex_region{{-0.25, 0.1, -0.25}, {0.25, 1.2, 0.25}};  // random vortex centres, uniform
    AxisMode vortex_axes = AxisMode::sphere;
    Vector<FixedVortex> fixed;
    CameraSpec camera;
    ColorRamp ramp;
    double length_scale = 1.0;  // the flame's size: sets the coincidence distance
};

}  // namespace flame3d
