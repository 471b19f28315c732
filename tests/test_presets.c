/* The presets reproduce the paper's table (paper 4): at 24 steps per second
 * the mean live particle count over frames 50 to 240 is 80 for the candle and
 * 200 for the bonfire (within 10%), with 10 triangles per particle. */
#include <flame3d.h>
#include <string.h>

#include "check.h"

static void check_preset(const char *name, double mean_particles) {
    for (uint64_t seed = 1; seed <= 3; ++seed) {
        flame_config cfg;
        flame_config_init(&cfg);
        cfg.preset = name;
        cfg.seed = seed;
        flame_t *f = NULL;
        assert_ok(flame_create(&cfg, &f));
        double sum = 0;
        int frames = 0;
        for (int frame = 1; frame <= 240; ++frame) {
            assert_ok(flame_step(f, 1.0 / 24));
            if (frame >= 50) {
                sum += flame_particle_count(f);
                ++frames;
            }
        }
        const double mean = sum / frames;
        print_message("%s seed %d: mean %.2f particles over frames 50-240\n", name, (int)seed, mean);
        assert_near(mean, mean_particles, 0.1 * mean_particles);
        int32_t id;
        double K;
        assert_ok(flame_param_find("render.triangles", &id));
        assert_ok(flame_get_param(f, id, &K));
        assert_true(K == 10.0);
        flame_camera cam;
        assert_ok(flame_default_camera(f, 1.0f, &cam));
        uint32_t vertices = 0;
        assert_ok(flame_build_mesh(f, &cam, NULL, 0, &vertices));
        assert_int_equal(vertices, 30 * flame_particle_count(f));
        flame_destroy(f);
    }
}

static void test_candle(void **state) { (void)state; check_preset("candle", 80.0); }
static void test_bonfire(void **state) { (void)state; check_preset("bonfire", 200.0); }

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_candle),
        cmocka_unit_test(test_bonfire),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
