/* png_write: see png_write.h. */
#include "png_write.h"

#include <png.h>
#include <stdio.h>
#include <string.h>

int write_png_rgba(const char *path, const uint8_t *rgba, uint32_t width, uint32_t height,
                   size_t stride_bytes, char *err, size_t err_size)
{
    png_image image;

    if (path == NULL || rgba == NULL || width == 0 || height == 0 ||
        stride_bytes < 4 * (size_t)width || stride_bytes > 0x7fffffff) {
        if (err_size > 0)
            snprintf(err, err_size, "%s: bad image (%ux%u, stride %zu bytes)",
                     path ? path : "(null)", (unsigned)width, (unsigned)height, stride_bytes);
        return -1;
    }

    memset(&image, 0, sizeof image);
    image.version = PNG_IMAGE_VERSION;
    image.width = width;
    image.height = height;
    image.format = PNG_FORMAT_RGBA;
    /* The simplified API takes the stride in components; one byte each here. */
    if (!png_image_write_to_file(&image, path, 0, rgba, (png_int_32)stride_bytes, NULL)) {
        if (err_size > 0)
            snprintf(err, err_size, "%s: %s", path, image.message);
        png_image_free(&image);
        return -1;
    }
    png_image_free(&image);
    return 0;
}
