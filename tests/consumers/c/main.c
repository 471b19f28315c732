/* A C program built against an installed flame3d through pkg-config
   (tests/install_test.sh): create a candle, step it, render it, check. */
#include <flame3d.h>

#include <stdio.h>
#include <stdlib.h>

int main(void) {
    if (flame_version_number() / 10000 != FLAME_VERSION_MAJOR) {
        fprintf(stderr, "c consumer: header %d.x, library %s\n", FLAME_VERSION_MAJOR,
                flame_version_string());
        return 1;
    }
    flame_config cfg;
    flame_config_init(&cfg);
    cfg.preset = "candle";
    flame_t *f = NULL;
    if (flame_create(&cfg, &f) != FLAME_OK) {
        fprintf(stderr, "c consumer: %s\n", flame_last_error(NULL));
        return 1;
    }
    flame_camera cam;
    enum { W = 32, H = 32 };
    static uint8_t rgba[W * H * 4];
    unsigned lit = 0;
    for (int i = 0; i < 24; ++i)
        if (flame_step(f, 1.0 / 24) != FLAME_OK) return 1;
    if (flame_default_camera(f, 1.0f, &cam) != FLAME_OK ||
        flame_render_rgba(f, &cam, rgba, W, H, W * 4) != FLAME_OK) {
        fprintf(stderr, "c consumer: %s\n", flame_last_error(f));
        return 1;
    }
    for (int i = 0; i < W * H; ++i) lit += rgba[4 * i + 3] != 0;
    printf("c consumer: flame3d %s, %u particles, %u lit pixels\n", flame_version_string(),
           flame_particle_count(f), lit);
    flame_destroy(f);
    return lit > 0 ? 0 : 1;
}
