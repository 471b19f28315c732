/* Scene files (issue 5): the TOML format of docs/scenes.md, through the
 * public API. A bad scene is refused with FLAME_ERR_PARSE and a message with
 * the line, the column and what was expected; an unknown key is an error. */
#include <flame3d.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"

static const char *docs_path = NULL; /* docs/scenes.md, from the command line */

static flame_result create_scene(const char *text, flame_t **f) {
    flame_config cfg;
    flame_config_init(&cfg);
    cfg.scene_text = text;
    return flame_create(&cfg, f);
}

static uint64_t hash_after(flame_t *f, int steps) {
    for (int i = 0; i < steps; ++i) assert_ok(flame_step(f, 1.0 / 24));
    uint64_t h = 0;
    assert_ok(flame_state_hash(f, &h));
    return h;
}

/* A scene that is only `base = "candle"` is the candle, bit for bit; the
 * scene text wins over the preset field. */
static void test_base_is_the_preset(void **state) {
    (void)state;
    for (int32_t i = 0; i < flame_preset_count(); ++i) {
        char text[128];
        snprintf(text, sizeof text, "base = \"%s\"\n", flame_preset_name(i));
        flame_config cfg;
        flame_config_init(&cfg);
        cfg.scene_text = text;
        cfg.preset = "candle";
        flame_t *a = NULL, *b = NULL;
        assert_ok(flame_create(&cfg, &a));
        cfg.scene_text = NULL;
        cfg.preset = flame_preset_name(i);
        assert_ok(flame_create(&cfg, &b));
        assert_true(hash_after(a, 30) == hash_after(b, 30));
        flame_destroy(a);
        flame_destroy(b);
    }
}

/* Parameters by stable name, as quoted keys, dotted keys or nested tables. */
static void test_params_three_ways(void **state) {
    (void)state;
    const char *texts[] = {
        "[params]\n\"buoyancy.k\" = 2.5\n\"vortex.count\" = 3\n",
        "[params]\nbuoyancy.k = 2.5\nvortex.count = 3\n",
        "[params.buoyancy]\nk = 2.5\n[params.vortex]\ncount = 3\n",
    };
    for (int i = 0; i < 3; ++i) {
        flame_t *f = NULL;
        assert_ok(create_scene(texts[i], &f));
        double k = 0, n = 0;
        assert_ok(flame_get_param(f, FLAME_PARAM_BUOYANCY_K, &k));
        assert_ok(flame_get_param(f, FLAME_PARAM_VORTEX_COUNT, &n));
        assert_true(k == 2.5 && n == 3.0);
        flame_destroy(f);
    }
}

/* The effects a scene lists are the ones it has. */
static void test_effects_listed(void **state) {
    (void)state;
    flame_t *f = NULL;
    assert_ok(create_scene("effects = [\"buoyancy\", \"wind\"]\n[params]\nwind.x = 1\n", &f));
    uint32_t m = 0;
    assert_ok(flame_get_effects(f, &m));
    assert_int_equal(m, FLAME_EFFECT_BUOYANCY | FLAME_EFFECT_WIND);
    double curve = -1;
    assert_ok(flame_get_param(f, FLAME_PARAM_TEMPERATURE_CURVE, &curve));
    assert_true(curve == 0.0);
    flame_destroy(f);
}

typedef struct bad_scene {
    const char *text;
    const char *where; /* "line L, column C" */
    const char *what;  /* a word of the message */
} bad_scene;

static const bad_scene bad[] = {
    {"name = \"x\"\n[params\n", "line 2, column", "expected"},
    {"name = \"x\"\ncolour = 1\n", "line 2, column 1", "unknown key 'colour'"},
    {"[params]\nbuoyancy.kk = 1\n", "line 2, column 1", "unknown parameter 'buoyancy.kk'"},
    {"[params]\n\nemit.rate = -5\n", "line 3, column", "emit.rate"},
    {"[params]\nemit.grid = 2.5\n", "line 2, column", "integer"},
    {"[params]\nbuoyancy.k = \"high\"\n", "line 2, column", "expected a number"},
    {"[params]\nvortex.radius_min = 5\nvortex.radius_max = 1\n", "line 1, column", "vortex.radius_min"},
    {"effects = [\"buoyancy\", \"magic\"]\n", "line 1, column", "unknown effect 'magic'"},
    {"effects = [\"buoyancy\"]\n[params]\ntemperature.curve = 1\n", "line 1, column", "disagree"},
    {"[[fixed_vortices]]\ncentre = [0,0,0]\naxis = [0,1,0]\nradius = 1\ncore = 2\nspeed = 1\n",
     "line 5, column", "core"},
    {"[[fixed_vortices]]\ncentre = [0,0,0]\naxis = [0,0,0]\nradius = 1\ncore = 0.5\nspeed = 1\n",
     "line 3, column", "non-zero"},
    {"[[fixed_vortices]]\ncentre = [0,0]\naxis = [0,1,0]\nradius = 1\ncore = 0.5\nspeed = 1\n",
     "line 2, column", "3 numbers"},
    {"[[fixed_vortices]]\ncentre = [0,0,0]\n", "line 1, column", "missing key"},
    {"[[color_ramp]]\nat = 0.5\nrgb = [1,1,1]\n[[color_ramp]]\nat = 0.2\nrgb = [0,0,0]\n",
     "line 5, column", "ascending"},
    {"[[emitters]]\nshape = \"grid\"\nsize = 1\n", "line 3, column 1", "emit.*"},
    {"[[emitters]]\nshape = \"star\"\n", "line 2, column", "unknown shape"},
    {"[vortex_region]\nmin = [1,1,1]\nmax = [0,0,0]\n", "line 1, column", "min <= max"},
    /* Points within +-1e9 (fuzz_scene: particles of an emitter at 8.9e58 came
       out of flame_get_particles infinite). */
    {"[[emitters]]\nshape = \"grid\"\nposition = [0, 2e9, 0]\n", "line 3, column", "position: 2e+09 is out of range"},
    {"[[emitters]]\nshape = \"grid\"\n[[emitters]]\nshape = \"disk\"\nposition = [8.9e58, 0, 0]\n",
     "line 5, column", "out of range"},
    {"[[fixed_vortices]]\ncentre = [0,0,-1e10]\naxis = [0,1,0]\nradius = 1\ncore = 0.5\nspeed = 1\n",
     "line 2, column", "centre"},
    {"[vortex_region]\nmin = [-1e300,0,0]\n", "line 2, column", "min"},
    {"[[updraft_rings]]\nheight = 1e12\nradius = 0.3\ncount = 6\nvortex_radius = 0.8\ncore = 0.2\nspeed = 0.8\n",
     "line 2, column", "height"},
    {"[camera]\neye = [0, 0, 1e20]\n", "line 2, column", "eye"},
    {"[camera]\nnear = 10\nfar = 1\n", "line 1, column", "near < far"},
    {"[camera]\nfov_y = 180\n", "line 2, column", "fov_y"},
    {"base = \"volcano\"\n", "line 1, column", "no preset named 'volcano'"},
    {"length_scale = 0\n", "line 1, column", "length_scale"},
    {"name = \"caf\xc3\xa9\"\n", "line 1, column 12", "ASCII"},
    {"# \xef\xb7\xbf\n", "line 1, column 3", "ASCII"},
};

/* Every bad scene: FLAME_ERR_PARSE, *out NULL, a message with the place and
 * what was expected. */
static void test_bad_scenes(void **state) {
    (void)state;
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        flame_t *f = (flame_t *)&f; /* not NULL: must be set to NULL */
        const flame_result r = create_scene(bad[i].text, &f);
        const char *msg = flame_last_error(NULL);
        if (r != FLAME_ERR_PARSE || f != NULL || !strstr(msg, bad[i].where) || !strstr(msg, bad[i].what)) {
            print_error("scene %d:\n%s\ngave %d: \"%s\"; wanted \"%s\" and \"%s\"\n", (int)i,
                        bad[i].text, (int)r, msg, bad[i].where, bad[i].what);
            fail();
        }
        assert_non_null(strstr(msg, "scene_text"));
    }
}

/* An older caller's config (0.1, without scene_text) is not read past its
 * struct_size: garbage where scene_text would be is ignored. */
static void test_old_config_ignores_scene_text(void **state) {
    (void)state;
    flame_config cfg;
    flame_config_init(&cfg);
    cfg.scene_text = "this is not toml [[[";
    cfg.struct_size = 24; /* 0.1's size */
    flame_t *f = NULL;
    assert_ok(flame_create(&cfg, &f));
    flame_destroy(f);
}

/* The example of docs/scenes.md, which shows every key, is a valid scene. */
static void test_docs_example(void **state) {
    (void)state;
    assert_non_null(docs_path);
    FILE *in = fopen(docs_path, "rb");
    assert_non_null(in);
    static char doc[1 << 16];
    const size_t n = fread(doc, 1, sizeof doc - 1, in);
    fclose(in);
    doc[n] = '\0';
    const char *open = strstr(doc, "```toml\n");
    assert_non_null(open);
    open += strlen("```toml\n");
    const char *close = strstr(open, "```");
    assert_non_null(close);
    char *text = malloc((size_t)(close - open) + 1);
    memcpy(text, open, (size_t)(close - open));
    text[close - open] = '\0';
    flame_t *f = NULL;
    const flame_result r = create_scene(text, &f);
    if (r != FLAME_OK) print_error("docs/scenes.md example: %s\n", flame_last_error(NULL));
    assert_int_equal(r, FLAME_OK);
    assert_true(hash_after(f, 24) != 0);
    assert_true(flame_particle_count(f) > 0);
    flame_destroy(f);
    free(text);
}

int main(int argc, char **argv) {
    if (argc > 1) docs_path = argv[1];
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_base_is_the_preset),
        cmocka_unit_test(test_params_three_ways),
        cmocka_unit_test(test_effects_listed),
        cmocka_unit_test(test_bad_scenes),
        cmocka_unit_test(test_old_config_ignores_scene_text),
        cmocka_unit_test(test_docs_example),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
