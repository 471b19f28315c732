// The CPU rasteriser: OpenGL's pixel-centre and top-left rules, clipping at
// the near plane, perspective-correct Gouraud interpolation (MODEL.md 4).
#include <cmath>
#include <vector>
extern "C" {
#include "check.h"
}
#include "camera.hpp"
#include "rasterizer.hpp"

using namespace flame3d;

constexpr int W = 64, H = 64;

struct Image {
    std::vector<float> px = std::vector<float>(W * H * 3, 0.0f);
    Tile tile() { return Tile{px.data(), 0, 0, W, H, W, H}; }
    float at(int x, int y, int c = 0) const { return px[(y * W + x) * 3 + c]; }
};

// A vertex at window position (X, Y) with w = 1 (exact for W = H = 64).
static ClipVertex win(double X, double Y, float c0, float c1 = 0, float c2 = 0) {
    return {2.0 * X / W - 1.0, 2.0 * Y / H - 1.0, 0.0, 1.0, {c0, c1, c2}};
}

static void draw(Image &img, const ClipVertex &a, const ClipVertex &b, const ClipVertex &c) {
    const ClipVertex t[3] = {a, b, c};
    Tile tl = img.tile();
    draw_triangle(t, tl);
}

// A rectangle cut into jittered triangles (vertices on pixel centres, edges
// through centres, subpixel positions): every pixel whose centre is inside is
// counted exactly once. On the rectangle's own edges through pixel centres the
// left and top edges are in, the right and bottom out.
static void test_top_left_tiling(void **) {
    const int n = 12;
    const double x0 = 8.5, y0 = 8.5, step = 4.0;
    double gx[n + 1][n + 1], gy[n + 1][n + 1];
    for (int i = 0; i <= n; ++i)
        for (int j = 0; j <= n; ++j) {
            const bool inner = i > 0 && i < n && j > 0 && j < n;
            // Every other inner vertex jittered by k/256 pixel, the rest on centres.
            const double jx = inner && (i + j) % 2 ? std::fmod(i * 37.0 + j * 11.0, 255.0) / 256.0 - 0.5 : 0;
            const double jy = inner && (i + j) % 2 ? std::fmod(i * 13.0 + j * 71.0, 255.0) / 256.0 - 0.5 : 0;
            gx[i][j] = x0 + step * i + jx;
            gy[i][j] = y0 + step * j + jy;
        }
    Image img;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            const ClipVertex a = win(gx[i][j], gy[i][j], 1, 1, 1), b = win(gx[i + 1][j], gy[i + 1][j], 1, 1, 1);
            const ClipVertex c = win(gx[i + 1][j + 1], gy[i + 1][j + 1], 1, 1, 1), d = win(gx[i][j + 1], gy[i][j + 1], 1, 1, 1);
            // Alternate the diagonal and the winding.
            if ((i + j) % 2) { draw(img, a, b, c); draw(img, a, d, c); }
            else { draw(img, b, a, d); draw(img, b, c, d); }
        }
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const bool inside = x >= 8 && x <= 55 && y >= 9 && y <= 56;
            if (std::fabs(img.at(x, y) - (inside ? 1.0f : 0.0f)) > 1e-5f) {
                print_error("pixel (%d, %d) = %g, expected %d\n", x, y, img.at(x, y), inside);
                fail();
            }
        }
}

// A fan of 8 triangles centred on a pixel centre, with spokes through pixel
// centres: no pixel counted twice (no bright spokes), none left out.
static void test_fan_no_spokes(void **) {
    Image flat, shaded;
    const double cx = 32.5, cy = 32.5, r = 10.0;
    for (int k = 0; k < 8; ++k) {
        const double a0 = 2 * M_PI * k / 8, a1 = 2 * M_PI * (k + 1) / 8;
        const double x0 = cx + r * std::cos(a0), y0 = cy + r * std::sin(a0);
        const double x1 = cx + r * std::cos(a1), y1 = cy + r * std::sin(a1);
        draw(flat, win(cx, cy, 1), win(x0, y0, 1), win(x1, y1, 1));
        draw(shaded, win(cx, cy, 1), win(x0, y0, 0), win(x1, y1, 0));
    }
    int covered = 0;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const float v = flat.at(x, y);
            assert_true(v == 0.0f || std::fabs(v - 1.0f) < 1e-5f);
            covered += v > 0.5f;
            // Gouraud: 1 at the centre, falling linearly to 0 at the rim.
            assert_true(shaded.at(x, y) <= 1.0f + 1e-6f);
        }
    // The octagon's area is 2 sqrt(2) r^2 = 282.8 pixels.
    assert_true(covered >= 270 && covered <= 296);
    assert_near(shaded.at(32, 32), 1.0, 1e-6);
    assert_near(shaded.at(37, 32), 0.5, 1e-6);  // half way along a spoke
}

static flame_camera eye_camera() {
    flame_camera cam;
    // Eye at the origin looking down -z: the view matrix is the identity.
    const std::string bad = camera_look_at(cam, {0, 0, 0}, {0, 0, -1}, {0, 1, 0}, 90.0, 1.0, 1.0, 10.0);
    assert_true(bad.empty());
    return cam;
}

static ClipVertex eye_vertex(const flame_camera &cam, Vec3 e, float r, float g, float b) {
    const Vec4 c = transform(cam.proj, e.x, e.y, e.z, 1.0);
    return {c.x, c.y, c.z, c.w, {r, g, b}};
}

// A triangle crossing the near plane (one vertex behind the eye) draws what
// lies in front of the plane, the same as its clipped quad drawn directly;
// never an inverted triangle.
static void test_near_clipping(void **) {
    const flame_camera cam = eye_camera();
    const Vec3 A{-1, -1, -2}, B{1, -1, -2}, C{0, 1, 1};
    Image crossing, clipped;
    {
        const ClipVertex t[3] = {eye_vertex(cam, A, 1, 0, 0), eye_vertex(cam, B, 0, 1, 0),
                                 eye_vertex(cam, C, 0, 0, 1)};
        Tile tl = crossing.tile();
        draw_triangle(t, tl);
    }
    // The edges cross z = -1 at a third of the way to C.
    const Vec3 Q1{-2.0 / 3, -1.0 / 3, -1}, Q2{2.0 / 3, -1.0 / 3, -1};
    const float t = 1.0f / 3;
    {
        const ClipVertex a = eye_vertex(cam, A, 1, 0, 0), b = eye_vertex(cam, B, 0, 1, 0);
        const ClipVertex q2 = eye_vertex(cam, Q2, 0, 1 - t, t), q1 = eye_vertex(cam, Q1, 1 - t, 0, t);
        const ClipVertex t1[3] = {a, b, q2}, t2[3] = {a, q2, q1};
        Tile tl = clipped.tile();
        draw_triangle(t1, tl);
        draw_triangle(t2, tl);
    }
    double sum = 0;
    for (size_t i = 0; i < crossing.px.size(); ++i) {
        assert_near(crossing.px[i], clipped.px[i], 1e-4);
        sum += crossing.px[i];
    }
    assert_true(sum > 100.0);
    // Entirely behind the eye: nothing.
    Image behind;
    const ClipVertex t3[3] = {eye_vertex(cam, {-1, -1, 2}, 1, 1, 1), eye_vertex(cam, {1, -1, 2}, 1, 1, 1),
                              eye_vertex(cam, {0, 1, 3}, 1, 1, 1)};
    Tile tl = behind.tile();
    draw_triangle(t3, tl);
    for (float v : behind.px) assert_true(v == 0.0f);
}

// Colours are interpolated perspective-correctly: the colour at a pixel is the
// colour of the point of the triangle seen through its centre, interpolated
// linearly in 3D.
static void test_perspective_correct(void **) {
    const flame_camera cam = eye_camera();
    const Vec3 A{-2, -2, -2}, B{2, -1, -6}, C{0, 2, -3};
    Image img;
    const ClipVertex t[3] = {eye_vertex(cam, A, 1, 0, 0), eye_vertex(cam, B, 0, 1, 0),
                             eye_vertex(cam, C, 0, 0, 1)};
    Tile tl = img.tile();
    draw_triangle(t, tl);
    const Vec3 n = cross(B - A, C - A);
    int checked = 0;
    for (int y = 4; y < H; y += 6)
        for (int x = 4; x < W; x += 6) {
            if (img.at(x, y, 0) + img.at(x, y, 1) + img.at(x, y, 2) == 0.0f) continue;
            // The ray through the pixel centre (fov 90, aspect 1: NDC = eye x/-z).
            const Vec3 dir{2.0 * (x + 0.5) / W - 1.0, 2.0 * (y + 0.5) / H - 1.0, -1.0};
            const double s = dot(n, A) / dot(n, dir);
            const Vec3 P = s * dir;
            const double area = dot(n, n);
            const double la = dot(cross(B - P, C - P), n) / area;
            const double lb = dot(cross(C - P, A - P), n) / area;
            const double lc = 1.0 - la - lb;
            if (la < 0.02 || lb < 0.02 || lc < 0.02) continue;  // away from the edges
            assert_near(img.at(x, y, 0), la, 2e-3);
            assert_near(img.at(x, y, 1), lb, 2e-3);
            assert_near(img.at(x, y, 2), lc, 2e-3);
            ++checked;
        }
    assert_true(checked > 10);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_top_left_tiling),
        cmocka_unit_test(test_fan_no_spokes),
        cmocka_unit_test(test_near_clipping),
        cmocka_unit_test(test_perspective_correct),
    };
    return cmocka_run_group_tests(tests, nullptr, nullptr);
}
