// The camera: OpenGL's look-at and perspective matrices, column-major.
#pragma once
#include <string>

#include "flame3d.h"
#include "vec3.hpp"

namespace flame3d {

// Fill cam as gluLookAt and gluPerspective. Returns "" or what is wrong
// (cam is then untouched).
std::string camera_look_at(flame_camera &cam, Vec3 eye, Vec3 target, Vec3 up, double fov_y_degrees,
                           double aspect, double z_near, double z_far);

// "" when every matrix entry is finite, else the message.
std::string camera_check(const flame_camera &cam);

// p transformed by the column-major 4x4 matrix m (w = 1 in), as x, y, z, w.
struct Vec4 {
    double x, y, z, w;
};
inline Vec4 transform(const float *m, double x, double y, double z, double w = 1.0) {
    return {m[0] * x + m[4] * y + m[8] * z + m[12] * w, m[1] * x + m[5] * y + m[9] * z + m[13] * w,
            m[2] * x + m[6] * y + m[10] * z + m[14] * w, m[3] * x + m[7] * y + m[11] * z + m[15] * w};
}

}  // namespace flame3d
