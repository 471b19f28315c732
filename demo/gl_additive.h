/*
 * How the demo draws a flame3d mesh with OpenGL, shared by the demo, the
 * OSMesa oracle test (tests/test_oracle.c) and the renderer benchmark
 * (bench/bench_render.c), so that all three draw the same way: fragments
 * added (GL_ONE, GL_ONE) into a float buffer with no clamping, no depth test,
 * no culling, smooth shading (paper section 3), and the float sums turned
 * into 8 bits exactly as flame_render_rgba does. Include after <GL/gl.h> and
 * <GL/glext.h>; header-only.
 */
#ifndef FLAME3D_GL_ADDITIVE_H
#define FLAME3D_GL_ADDITIVE_H

#include <stdint.h>

/* The additive state for a current context of width x height; returns 0, or
   -1 when OpenGL reported an error. */
static inline int flame_gl_additive_state(int32_t width, int32_t height)
{
    glClampColor(GL_CLAMP_VERTEX_COLOR, GL_FALSE);
    glClampColor(GL_CLAMP_FRAGMENT_COLOR, GL_FALSE);
    glClampColor(GL_CLAMP_READ_COLOR, GL_FALSE);
    glDisable(GL_DEPTH_TEST);
    glDisable(GL_CULL_FACE);
    glDisable(GL_LIGHTING);
    glDisable(GL_DITHER);
    glEnable(GL_BLEND);
    glBlendFunc(GL_ONE, GL_ONE);
    glShadeModel(GL_SMOOTH);
    glViewport(0, 0, width, height);
    glClearColor(0.0f, 0.0f, 0.0f, 0.0f);
    glEnableClientState(GL_VERTEX_ARRAY);
    glEnableClientState(GL_COLOR_ARRAY);
    return glGetError() == GL_NO_ERROR ? 0 : -1;
}

/* One float channel to 8 bits as flame_render_rgba converts it: clamped to
   [0, 1], NaN as 0, rounded. */
static inline uint8_t flame_gl_to_byte(float v)
{
    float c = v > 0.0f ? (v < 1.0f ? v : 1.0f) : 0.0f;
    return (uint8_t)(c * 255.0f + 0.5f);
}

#endif
