/* The presets reproduce the paper's table (paper 4): at 24 steps per second
 * the mean live particle count over frames 50 to 240 is 80 for the candle and
 * 200 for the bonfire (within 10%), with 10 triangles per particle. */
#include <flame3d.h>
#include <stdlib.h>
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

/* Every preset runs and draws; the gas burner has no random vortices and no
 * interaction (it is cheap); the flat flame moves in the plane z = 0 only. */
static void test_every_preset(void **state) {
    (void)state;
    const char *names[] = {"candle", "bonfire", "torch", "gas_burner", "wall", "flat"};
    assert_int_equal(flame_preset_count(), 6);
    for (int i = 0; i < 6; ++i) {
        assert_string_equal(flame_preset_name(i), names[i]);
        flame_config cfg;
        flame_config_init(&cfg);
        cfg.preset = names[i];
        flame_t *f = NULL;
        assert_ok(flame_create(&cfg, &f));
        for (int s = 0; s < 48; ++s) assert_ok(flame_step(f, 1.0 / 24));
        const uint32_t n = flame_particle_count(f);
        assert_true(n > 0);
        flame_camera cam;
        assert_ok(flame_default_camera(f, 1.0f, &cam));
        uint32_t vertices = 0;
        assert_ok(flame_build_mesh(f, &cam, NULL, 0, &vertices));
        assert_true(vertices > 0);
        flame_stats st;
        st.struct_size = sizeof st;
        assert_ok(flame_get_stats(f, &st));
        if (i == 3) {
            assert_false(st.effects & (FLAME_EFFECT_RANDOM_VORTICES | FLAME_EFFECT_INTERACTION));
            assert_int_equal(st.pair_interactions, 0);
        }
        if (i == 5) {
            float *pos = malloc(3 * sizeof(float) * n);
            uint32_t got = 0;
            assert_ok(flame_get_particles(f, pos, NULL, n, &got));
            for (uint32_t k = 0; k < got; ++k) assert_true(pos[3 * k + 2] == 0.0f);
            free(pos);
        }
        flame_destroy(f);
    }
}

static void test_candle(void **state) { (void)state; check_preset("candle", 80.0); }
static void test_bonfire(void **state) { (void)state; check_preset("bonfire", 200.0); }

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_candle),
        cmocka_unit_test(test_bonfire),
        cmocka_unit_test(test_every_preset),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
