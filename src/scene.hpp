// A validated scene: the parameters plus what scalar parameters cannot hold
// (where the emitter and the vortex region are, the fixed vortices, the camera).
// The presets (presets.cpp) are Scenes.
#pragma once
#include <string>
#include <vector>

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

struct Box {
    Vec3 lo, hi;
};

struct CameraSpec {
    Vec3 eye, target, up;
    double fov_y_degrees, z_near, z_far;
};

struct Scene {
    std::string name;
    Params params;
    Vec3 emitter_centre;        // centre of the square N x N emitter (a horizontal plane)
    Box vortex_region;          // random vortex centres are uniform in this box
    AxisMode vortex_axes = AxisMode::sphere;
    std::vector<FixedVortex> fixed;
    CameraSpec camera;
    double length_scale = 1.0;  // the flame's size: sets the coincidence distance
};

}  // namespace flame3d
