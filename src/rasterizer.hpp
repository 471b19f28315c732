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
// of width w from row y0 upward.
struct Tile {
    float *accum;
    int32_t x0, y0, w, h;
    int32_t image_width, image_height;
    bool replace = false;       // write instead of add (render.accumulate = 0)
    int samples = 1;            // per pixel: 1 (the centre), 4 or 16 (render.samples)
    uint64_t triangles = 0;     // triangles rasterised, after clipping
    uint64_t pixels = 0;        // pixel writes
};

// Clip a triangle to the near and far planes (and a guard band far outside
// the view), then add (or write) its pixels that lie in the tile.
void draw_triangle(const ClipVertex tri[3], Tile &tile);

}  // namespace flame3d
