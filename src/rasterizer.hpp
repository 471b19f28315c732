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
    uint64_t triangles = 0;     // triangles rasterised, after clipping
    uint64_t pixels = 0;        // pixel writes
};

// The rules a triangle's vertex goes through, shared with the renderer's splat
// kernel so that both see the same snapped positions.
// Inside the near and far planes and the guard band: a triangle whose three
// vertices are all inside is drawn unclipped.
bool inside_clip_volume(const ClipVertex &v);
// The window position in 1/256 pixel, as draw_triangle snaps an unclipped
// vertex; false when it has none (w <= 0, NaN, overflow).
bool snap_vertex(const ClipVertex &v, int32_t image_width, int32_t image_height, int64_t &x,
                 int64_t &y);

// Clip a triangle to the near and far planes (and a guard band far outside
// the view), then add (or write) its pixels that lie in the tile.
void draw_triangle(const ClipVertex tri[3], Tile &tile);

}  // namespace flame3d
