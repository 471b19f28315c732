#include "splat.hpp"

#include <algorithm>
#include <cmath>

#include "color.hpp"
#include "camera.hpp"
#include "simulation.hpp"

namespace flame3d {

Fan::Fan(const flame_camera &cam, int K, float radius) : triangles(K) {
    // The rows of the view matrix are the camera's axes in world space.
    for (int j = 0; j < 3; ++j) {
        right[j] = cam.view[j * 4 + 0];
        up[j] = cam.view[j * 4 + 1];
    }
    // The view's linear part applied to the world axes: the fan's plane in eye
    // space, exactly as the world-space mesh maps there.
    for (int r = 0; r < 3; ++r) {
        eye_right[r] = eye_up[r] = 0.0;
        for (int j = 0; j < 3; ++j) {
            eye_right[r] += static_cast<double>(cam.view[j * 4 + r]) * right[j];
            eye_up[r] += static_cast<double>(cam.view[j * 4 + r]) * up[j];
        }
    }
    // A look-at view's rotation is orthonormal to float precision: its axes
    // map to the eye's unit axes but for rounding (about 1e-8), which would
    // tilt every fan out of its plane of constant depth by that much. Taken
    // as exact, a fan's vertices share one clip w bit for bit (the splat
    // kernel divides once), at a cost of 1e-8 of the radius in position.
    auto snap_axis = [](double v[3], int axis) {
        double off = 0.0;
        for (int r = 0; r < 3; ++r) off = std::max(off, std::fabs(v[r] - (r == axis ? 1.0 : 0.0)));
        if (off < 1e-6)
            for (int r = 0; r < 3; ++r) v[r] = r == axis ? 1.0 : 0.0;
    };
    snap_axis(eye_right, 0);
    snap_axis(eye_up, 1);
    for (int r = 0; r < 4; ++r) {
        clip_right[r] = clip_up[r] = 0.0;
        for (int j = 0; j < 3; ++j) {
            clip_right[r] += static_cast<double>(cam.proj[j * 4 + r]) * eye_right[j];
            clip_up[r] += static_cast<double>(cam.proj[j * 4 + r]) * eye_up[j];
        }
    }
    for (int j = 0; j < 4; ++j) clip_reach[j] = 0.0;
    for (int i = 0; i < K; ++i) {
        const double a = 2.0 * M_PI * i / K;
        rim_x[i] = static_cast<float>(radius * std::cos(a));
        rim_y[i] = static_cast<float>(radius * std::sin(a));
        for (int j = 0; j < 4; ++j)
            clip_reach[j] = std::max(clip_reach[j], std::fabs(rim_x[i] * clip_right[j] + rim_y[i] * clip_up[j]));
    }
}

bool make_splat_centre(const Simulation &sim, const flame_camera &cam, uint32_t i, Splat &sp) {
    const Params &p = sim.scene().params;
    const double cr = p[FLAME_PARAM_COLOR_R], cg = p[FLAME_PARAM_COLOR_G], cb = p[FLAME_PARAM_COLOR_B];
    const double e_s = p[FLAME_PARAM_COLOR_THRESHOLD];
    const ParticleStore &s = sim.particles();
    const double e = sim.temperature_of(i);
    const ColorRamp &ramp = sim.scene().ramp;
    sp.c[0] = static_cast<float>(particle_color(ramp, 0, cr, e, e_s));
    sp.c[1] = static_cast<float>(particle_color(ramp, 1, cg, e, e_s));
    sp.c[2] = static_cast<float>(particle_color(ramp, 2, cb, e, e_s));
    if (!(sp.c[0] > 0.0f || sp.c[1] > 0.0f || sp.c[2] > 0.0f)) return false;
    const Vec3 w = sim.to_world({s.x[i], s.y[i], s.z[i]});
    sp.p[0] = static_cast<float>(w.x);
    sp.p[1] = static_cast<float>(w.y);
    sp.p[2] = static_cast<float>(w.z);
    // The eye position in double straight from the flame's frame: the
    // float camera's own error is then a shift of the whole flame, never
    // a loss of its shape, however far it stands from the origin.
    const Vec4 e0 = transform(cam.view, w.x, w.y, w.z);
    sp.e[0] = e0.x; sp.e[1] = e0.y; sp.e[2] = e0.z;
    // The fan lies in a plane of constant eye depth: the centre decides
    // the near and far planes (the rasteriser still clips exactly).
    const Vec4 c0 = transform(cam.proj, e0.x, e0.y, e0.z, 1.0);
    return c0.w > 0.0 && c0.z >= -c0.w && c0.z <= c0.w;
}

bool make_splat_bounds(const flame_camera &cam, const Fan &fan, int32_t width, int32_t height,
                       Splat &sp) {
    const Vec4 c0 = transform(cam.proj, sp.e[0], sp.e[1], sp.e[2], 1.0);
    // Bounds in normalised device coordinates from the rim.
    double lo_x = INFINITY, lo_y = INFINITY, hi_x = -INFINITY, hi_y = -INFINITY;
    bool behind = false;
    const double cc[4] = {c0.x, c0.y, c0.z, c0.w};
    for (int k = 0; k < fan.triangles; ++k) {
        double q[4];
        fan.rim_clip(cc, k, q);
        const Vec4 c1{q[0], q[1], q[2], q[3]};
        if (!(c1.w > 0.0)) { behind = true; break; }
        lo_x = std::min(lo_x, c1.x / c1.w); hi_x = std::max(hi_x, c1.x / c1.w);
        lo_y = std::min(lo_y, c1.y / c1.w); hi_y = std::max(hi_y, c1.y / c1.w);
    }
    if (!behind) {
        lo_x = std::min(lo_x, c0.x / c0.w); hi_x = std::max(hi_x, c0.x / c0.w);
        lo_y = std::min(lo_y, c0.y / c0.w); hi_y = std::max(hi_y, c0.y / c0.w);
        if (hi_x < -1.0 || lo_x > 1.0 || hi_y < -1.0 || lo_y > 1.0) return false;
    }
    if (width > 0 && height > 0) {
        if (behind) {
            sp.x0 = 0; sp.y0 = 0; sp.x1 = width - 1; sp.y1 = height - 1;
        } else {
            // Pixel centres at i + 0.5; one pixel of margin for rounding.
            auto px = [](double ndc, int32_t size) {
                return (ndc + 1.0) * 0.5 * size - 0.5;
            };
            sp.x0 = static_cast<int32_t>(std::max(0.0, std::floor(px(lo_x, width)) - 1));
            sp.x1 = static_cast<int32_t>(std::min(width - 1.0, std::ceil(px(hi_x, width)) + 1));
            sp.y0 = static_cast<int32_t>(std::max(0.0, std::floor(px(lo_y, height)) - 1));
            sp.y1 = static_cast<int32_t>(std::min(height - 1.0, std::ceil(px(hi_y, height)) + 1));
        }
    }
    return true;
}

bool make_splat(const Simulation &sim, const flame_camera &cam, const Fan &fan, uint32_t i,
                int32_t width, int32_t height, Splat &sp) {
    return make_splat_centre(sim, cam, i, sp) && make_splat_bounds(cam, fan, width, height, sp);
}

uint32_t collect_splats(const Simulation &sim, const flame_camera &cam, const Fan &fan,
                        int32_t width, int32_t height, Splat *out) {
    uint32_t n = 0;
    for (uint32_t i = 0; i < sim.particles().count; ++i) n += make_splat(sim, cam, fan, i, width, height, out[n]);
    return n;
}

}  // namespace flame3d
