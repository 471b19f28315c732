// The splat (paper 3 (2)-(3), Fig. 11): each particle becomes a fan of K
// triangles sharing the particle P0 as one vertex; the other two vertices of
// each lie on a circle of radius r_poly around P0 in the plane facing the
// camera (spanned by the camera's right and up axes). Colours: the particle's
// C_n at P0, black at the rim.
#pragma once
#include <cstdint>

#include "flame3d.h"

namespace flame3d {

class Simulation;

constexpr int max_fan_triangles = 64;

// The fan's plane and rim, shared by every particle of one render.
struct Fan {
    float right[3], up[3];  // world-space camera axes
    double eye_right[3], eye_up[3];  // the same axes in eye space (view's linear part)
    // The same axes in clip space (the projection's linear part, w = 0): a rim
    // vertex's clip position is the centre's plus rim_x, rim_y of these, as
    // the projection is linear, with 8 operations instead of 19.
    double clip_right[4], clip_up[4];
    // The largest |rim_x clip_right + rim_y clip_up| over the rim, per clip
    // coordinate: how far a rim vertex can lie from the centre.
    double clip_reach[4];
    // r cos, r sin of each rim angle; 0 past the rim (vector code loads 8 at once)
    float rim_x[max_fan_triangles] = {}, rim_y[max_fan_triangles] = {};
    int triangles;

    Fan(const flame_camera &cam, int K, float radius);

    // Rim vertex i (0 <= i < K) of a particle at p, in world space.
    void rim(const float p[3], int i, float out[3]) const {
        for (int j = 0; j < 3; ++j) out[j] = p[j] + rim_x[i] * right[j] + rim_y[i] * up[j];
    }
    // In clip space, for a particle at clip position c.
    void rim_clip(const double c[4], int i, double out[4]) const {
        for (int j = 0; j < 4; ++j) out[j] = c[j] + rim_x[i] * clip_right[j] + rim_y[i] * clip_up[j];
    }
};

// A particle as the renderer sees it: position, colour, and its pixel bounds
// (window coordinates, y up, inclusive) once a viewport is known.
struct Splat {
    float p[3];    // world position (the exported mesh's)
    double e[3];   // eye position, from the flame's frame in double: a flame
                   // far from the origin keeps its shape in the CPU renderer
    float c[3];
    int32_t x0, y0, x1, y1;
};

// The splats that can put light in the image: coloured, between the near and
// far planes, and overlapping the view. With width/height > 0 the pixel
// bounds are filled too. Returns the number written to out (room for every
// live particle). Allocates nothing.
uint32_t collect_splats(const Simulation &sim, const flame_camera &cam, const Fan &fan,
                        int32_t width, int32_t height, Splat *out);
// The same for particle i alone, into sp: false when it is not drawn (sp is
// then partly written). Particles are independent: the renderer makes them
// in parallel.
bool make_splat(const Simulation &sim, const flame_camera &cam, const Fan &fan, uint32_t i,
                int32_t width, int32_t height, Splat &sp);
// make_splat in two parts: the centre (colour, positions, the near and far
// planes), then the bounds from the rim (and the test against the view). The
// splat kernel's setup finds exact bounds itself and needs only the first.
bool make_splat_centre(const Simulation &sim, const flame_camera &cam, uint32_t i, Splat &sp);
bool make_splat_bounds(const flame_camera &cam, const Fan &fan, int32_t width, int32_t height,
                       Splat &sp);

}  // namespace flame3d
