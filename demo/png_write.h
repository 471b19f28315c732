/*
 * png_write: write an 8-bit RGBA image to a PNG file with libpng's simplified
 * API (no setjmp, no global state).
 */
#ifndef FLAME_DEMO_PNG_WRITE_H
#define FLAME_DEMO_PNG_WRITE_H

#include <stddef.h>
#include <stdint.h>

/**
 * Write width x height pixels of 8-bit R,G,B,A, top row first, rows
 * stride_bytes apart (>= 4 * width), to path as a PNG with alpha.
 * Returns 0 on success; on failure -1, with a message in err (err_size bytes,
 * may be 0).
 */
int write_png_rgba(const char *path, const uint8_t *rgba, uint32_t width, uint32_t height,
                   size_t stride_bytes, char *err, size_t err_size);

#endif /* FLAME_DEMO_PNG_WRITE_H */
