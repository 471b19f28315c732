// The CPU rasteriser: triangles in clip space, clipped, Gouraud shaded with
// perspective-correct colours, added into a float tile with no depth test
// (paper 3 (4), Fig. 12). It follows OpenGL's rules: a pixel is covered when
// its centre is; vertices snap to 1/256 pixel and edges are exact integer
// functions, so a centre on an edge shared by two triangles is counted once
// (the top-left rule): a fan has no bright spokes. With several samples a
// pixel (render.samples), each is tested and shaded the same way at its own
// place and the pixel gets their mean.
#pragma once
#include <cstdint>

namespace flame3d {

struct ClipVertex {
    double x, y, z, w;  // clip coordinates
    float c[3];         // linear RGB
};

// A rectangle of the image being accumulated: window coordinates (x right,
// y up from the bottom row, as OpenGL's), accum holds 3 floats a pixel, rows
// of width w from row y0 upward; by default interleaved (RGB RGB ...), or any
// other layout through the steps (the renderer's planes: one channel per
// plane, so that its splat kernel works on whole vectors of one channel).
struct Tile {
    float *accum;
    int32_t x0, y0, w, h;
    int32_t image_width, image_height;
    int32_t pixel_step = 3;     // floats from one pixel to the next in a row
    int32_t channel_step = 1;   // floats from one channel to the next
    int32_t row_step = 0;       // floats from one row to the next; 0: w * pixel_step
    bool replace = false;       // write instead of add (render.accumulate = 0)
    int samples = 1;            // per pixel: 1 (the centre), 4 or 16 (render.samples)
    uint64_t triangles = 0;     // triangles drawn, after clipping, whose pixel bounds meet the image:
                                // each counted by the tile holding the bounds' first pixel in the image
    uint64_t pixels = 0;        // pixel writes
};

// The rules a triangle's vertex goes through, shared with the renderer's splat
// kernel so that both see the same snapped positions (inline: the kernel's
// setup runs them for every rim vertex).

// Clipping against |x|, |y| <= guard * w keeps window coordinates of any
// image (up to 65536 pixels wide) within 2^27 / 256 pixels, so that edge
// functions on the 1/256 grid stay exact in 64-bit integers. Everything the
// guard band removes lies far outside the view.
constexpr double clip_guard = 8.0;

// Inside the near and far planes and the guard band (as draw_triangle's
// planes decide it for finite coordinates): a triangle whose three vertices
// are all inside is drawn unclipped.
inline bool inside_clip_volume(const ClipVertex &v) {
    return v.z + v.w >= 0 && -v.z + v.w >= 0 && v.x + clip_guard * v.w >= 0 &&
           -v.x + clip_guard * v.w >= 0 && v.y + clip_guard * v.w >= 0 && -v.y + clip_guard * v.w >= 0;
}

// std::llround for |x| < 2^52 (x - trunc(x) is then exact), without the call.
inline int64_t round_half_away(double x) {
    int64_t i = static_cast<int64_t>(x);
    const double frac = x - static_cast<double>(i);
    i += (frac >= 0.5) - (frac <= -0.5);
    return i;
}

// The window position in 1/256 pixel, as draw_triangle snaps an unclipped
// vertex; false when it has none.
// iw = 1 / v.w, given (a fan's vertices share it: one division for all).
inline bool snap_vertex(const ClipVertex &v, double iw, int32_t image_width, int32_t image_height,
                        int64_t &x, int64_t &y) {
    // The clip planes leave w >= 0, and w = 0 only where the triangle
    // touches the eye point itself (z = w = 0 satisfies every plane):
    // such a polygon has no finite image and draws nothing. The guard
    // band bounds |x / w| and |y / w| by 8 otherwise.
    if (!(v.w > 0.0)) return false;
    const double X = (v.x * iw + 1.0) * 0.5 * image_width, Y = (v.y * iw + 1.0) * 0.5 * image_height;
    if (!(X >= -1e9 && X <= 1e9 && Y >= -1e9 && Y <= 1e9)) return false;  // NaN or an overflow
    x = round_half_away(X * 256.0);
    y = round_half_away(Y * 256.0);
    return true;
}
inline bool snap_vertex(const ClipVertex &v, int32_t image_width, int32_t image_height, int64_t &x,
                        int64_t &y) {
    return snap_vertex(v, 1.0 / v.w, image_width, image_height, x, y);
}

// Clip a triangle to the near and far planes (and a guard band far outside
// the view), then add (or write) its pixels that lie in the tile.
void draw_triangle(const ClipVertex tri[3], Tile &tile);

}  // namespace flame3d
