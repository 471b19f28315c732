#include "camera.hpp"

#include <cmath>

#include "message.hpp"

namespace flame3d {

std::string camera_look_at(flame_camera &cam, Vec3 eye, Vec3 target, Vec3 up, double fov_y_degrees,
                           double aspect, double z_near, double z_far) {
    for (double v : {eye.x, eye.y, eye.z, target.x, target.y, target.z, up.x, up.y, up.z})
        if (!std::isfinite(v)) return "eye, target and up must be finite";
    if (!std::isfinite(fov_y_degrees) || !(fov_y_degrees > 0.0 && fov_y_degrees < 180.0))
        return strf("fov_y_degrees = %g must be in (0, 180)", fov_y_degrees);
    if (!std::isfinite(aspect) || !(aspect > 0.0))
        return strf("aspect = %g must be finite and > 0", aspect);
    if (!std::isfinite(z_near) || !std::isfinite(z_far) || !(z_near > 0.0) || !(z_far > z_near))
        return strf("z_near = %g and z_far = %g must satisfy 0 < z_near < z_far", z_near, z_far);
    const Vec3 d = target - eye;
    const double dl = length(d);
    if (!(dl > 0.0) || !std::isfinite(dl)) return "eye and target must differ";
    const Vec3 f = (1.0 / dl) * d;
    const Vec3 sv = cross(f, up);
    const double sl = length(sv);
    if (!(sl > 1e-12 * length(up)) || !std::isfinite(sl))
        return "up must be non-zero and not parallel to target - eye";
    const Vec3 s = (1.0 / sl) * sv;
    const Vec3 u = cross(s, f);
    const double t = std::tan(fov_y_degrees * M_PI / 360.0);
    const double fy = 1.0 / t;
    if (!std::isfinite(fy)) return strf("fov_y_degrees = %g is too small", fov_y_degrees);

    flame_camera c = {};
    auto V = [&c](int row, int col, double v) { c.view[col * 4 + row] = static_cast<float>(v); };
    V(0, 0, s.x); V(0, 1, s.y); V(0, 2, s.z); V(0, 3, -dot(s, eye));
    V(1, 0, u.x); V(1, 1, u.y); V(1, 2, u.z); V(1, 3, -dot(u, eye));
    V(2, 0, -f.x); V(2, 1, -f.y); V(2, 2, -f.z); V(2, 3, dot(f, eye));
    V(3, 3, 1.0);
    auto P = [&c](int row, int col, double v) { c.proj[col * 4 + row] = static_cast<float>(v); };
    P(0, 0, fy / aspect);
    P(1, 1, fy);
    P(2, 2, (z_far + z_near) / (z_near - z_far));
    P(2, 3, 2.0 * z_far * z_near / (z_near - z_far));
    P(3, 2, -1.0);
    std::string bad = camera_check(c);
    if (!bad.empty()) return "the camera's matrices overflow float: " + bad;
    cam = c;
    return "";
}

std::string camera_check(const flame_camera &cam) {
    for (int i = 0; i < 16; ++i) {
        if (!std::isfinite(cam.view[i])) return strf("cam->view[%d] is not finite", i);
        if (!std::isfinite(cam.proj[i])) return strf("cam->proj[%d] is not finite", i);
    }
    return "";
}

}  // namespace flame3d
