// After creation, stepping and rendering allocate nothing (DESIGN.md,
// "Allocation"; issue 7). This executable replaces the global allocation
// functions with counting ones (the library is C++ and allocates only through
// them) and counts every allocation, on any thread, while flames of every
// kind step and render: the candle, the bonfire (Barnes-Hut), a flame of
// 3,000 particles with the exact interaction, each on 1 and 2 pool threads
// and on a host task system; with 4 and 16 samples a pixel and without
// accumulation; and through flame_render_float and flame_build_mesh.
// The host's memory hooks of flame_config, counting (test_memory_hooks).
// And what creation reserves is not written until it is used (src/buffer.hpp):
// the resident memory of a flame of 2^22 particles of capacity.
// Not in the sanitizer build, whose runtime owns the allocation functions.
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>
#include <vector>

extern "C" {
#include "check.h"
}
#include "flame3d.h"

namespace {
std::atomic<bool> counting{false};
std::atomic<long> allocations{0};

void *counted(std::size_t n) {
    if (counting.load(std::memory_order_relaxed)) allocations.fetch_add(1);
    void *p = std::malloc(n ? n : 1);
    if (!p) throw std::bad_alloc();
    return p;
}

void *counted_aligned(std::size_t n, std::size_t align) {
    if (counting.load(std::memory_order_relaxed)) allocations.fetch_add(1);
    void *p = nullptr;
    if (posix_memalign(&p, align < sizeof(void *) ? sizeof(void *) : align, n ? n : 1) != 0)
        throw std::bad_alloc();
    return p;
}
}  // namespace

void *operator new(std::size_t n) { return counted(n); }
void *operator new[](std::size_t n) { return counted(n); }
void *operator new(std::size_t n, const std::nothrow_t &) noexcept {
    try { return counted(n); } catch (...) { return nullptr; }
}
void *operator new[](std::size_t n, const std::nothrow_t &) noexcept {
    try { return counted(n); } catch (...) { return nullptr; }
}
void *operator new(std::size_t n, std::align_val_t a) { return counted_aligned(n, static_cast<std::size_t>(a)); }
void *operator new[](std::size_t n, std::align_val_t a) { return counted_aligned(n, static_cast<std::size_t>(a)); }
void operator delete(void *p) noexcept { std::free(p); }
void operator delete[](void *p) noexcept { std::free(p); }
void operator delete(void *p, std::size_t) noexcept { std::free(p); }
void operator delete[](void *p, std::size_t) noexcept { std::free(p); }
void operator delete(void *p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void *p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void *p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void *p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace {

const char *const exact_scene =
    "name = \"exact\"\n"
    "effects = [\"random_vortices\", \"fixed_vortices\", \"interaction\", \"buoyancy\", "
    "\"wind\", \"vortex_drift\", \"temperature_fade\"]\n"
    "[params]\n"
    "emit.rate = 12000.0\n"
    "particle.lifetime = 0.25\n"
    "interaction.k = 0.00005\n"
    "vortex.count = 40\n"
    "vortex.drift = 0.3\n"
    "wind.x = 0.2\n";

// A host task system: every range on the caller, handed back through finish.
struct Host {
    flame_task_fn *task = nullptr;
    uint32_t count = 0, min_range = 1;
    void *context = nullptr;
};

void *host_enqueue(flame_task_fn *task, uint32_t count, uint32_t min_range, void *context,
                   void *user) {
    Host *h = static_cast<Host *>(user);
    h->task = task; h->count = count; h->min_range = min_range; h->context = context;
    return h;
}

void host_finish(void *, void *user) {
    const Host *h = static_cast<const Host *>(user);
    for (uint32_t b = 0, r = 0; b < h->count; b += h->min_range, ++r)
        h->task(b, b + h->min_range < h->count ? b + h->min_range : h->count, r % 2, h->context);
}

enum class Threads { one, two, host };

// Step and render a flame for a while, counting allocations after a warm-up
// (the first frames of every kind are counted too: nothing is allocated
// lazily).
long allocations_of(const char *preset, const char *text, Threads threads, int samples,
                    bool accumulate) {
    flame_config cfg;
    flame_config_init(&cfg);
    cfg.preset = preset;
    cfg.scene_text = text;
    flame_t *f = nullptr;
    assert_ok(flame_create(&cfg, &f));
    Host host;
    if (threads == Threads::two) assert_ok(flame_set_threads(f, 2));
    if (threads == Threads::host) assert_ok(flame_set_task_callbacks(f, 2, host_enqueue, host_finish, &host));
    assert_ok(flame_set_param(f, FLAME_PARAM_RENDER_SAMPLES, samples));
    assert_ok(flame_set_param(f, FLAME_PARAM_RENDER_ACCUMULATE, accumulate ? 1.0 : 0.0));
    const int32_t w = 160, h = 120;
    std::vector<uint8_t> rgba(static_cast<size_t>(w) * h * 4);
    std::vector<float> rgbf(static_cast<size_t>(w) * h * 4);
    std::vector<flame_vertex> mesh(1u << 20);
    std::vector<float> positions(3u << 16), temperatures(1u << 16);
    flame_camera cam;
    assert_ok(flame_default_camera(f, static_cast<float>(w) / h, &cam));
    flame_stats stats;
    stats.struct_size = sizeof stats;
    uint64_t hash = 0;
    uint32_t vertices = 0, got = 0;
    allocations = 0;
    counting = true;
    for (int s = 0; s < 12; ++s) {
        assert_ok(flame_step(f, 1.0 / 24.0));
        assert_ok(flame_render_rgba(f, &cam, rgba.data(), w, h, w * 4));
        assert_ok(flame_render_float(f, &cam, rgbf.data(), w, h, w * 16));
        assert_ok(flame_build_mesh(f, &cam, mesh.data(), static_cast<uint32_t>(mesh.size()), &vertices));
        assert_ok(flame_get_particles(f, positions.data(), temperatures.data(), 1u << 16, &got));
        assert_ok(flame_get_stats(f, &stats));
        assert_ok(flame_state_hash(f, &hash));
    }
    // A half frame and a zero step: other substep lengths, same rule.
    assert_ok(flame_step(f, 1.0 / 48.0));
    assert_ok(flame_step(f, 0.0));
    counting = false;
    assert_true(flame_particle_count(f) > 0);
    flame_destroy(f);
    return allocations.load();
}

void expect_none(const char *preset, const char *text, Threads threads, int samples, bool accumulate) {
    const long n = allocations_of(preset, text, threads, samples, accumulate);
    if (n != 0)
        print_error("%s, %s, samples %d, accumulate %d: %ld allocations in step/render\n",
                    preset ? preset : "scene text",
                    threads == Threads::one ? "1 thread" : threads == Threads::two ? "2 threads" : "host",
                    samples, accumulate, n);
    assert_int_equal(n, 0);
}

void test_presets_allocate_nothing(void **) {
    for (const char *p : {"candle", "bonfire", "torch", "gas_burner", "wall", "flat"})
        for (Threads t : {Threads::one, Threads::two, Threads::host}) expect_none(p, nullptr, t, 1, true);
}

void test_exact_interaction_allocates_nothing(void **) {
    for (Threads t : {Threads::one, Threads::two, Threads::host}) expect_none(nullptr, exact_scene, t, 1, true);
}

void test_render_modes_allocate_nothing(void **) {
    for (int samples : {4, 16})
        for (bool acc : {true, false}) expect_none("bonfire", nullptr, Threads::two, samples, acc);
    expect_none("candle", nullptr, Threads::one, 1, false);
}

// Resident memory of this process in KB (Linux's /proc), -1 where unknown.
long rss_kb() {
    FILE *f = std::fopen("/proc/self/status", "r");
    if (!f) return -1;
    char line[256];
    long v = -1;
    while (std::fgets(line, sizeof line, f))
        if (!std::strncmp(line, "VmRSS:", 6)) std::sscanf(line + 6, "%ld", &v);
    std::fclose(f);
    return v;
}

// flame_create reserves for the capacity (about 550 bytes a particle) but
// writes only what the flame uses: a candle with room for 2^22 particles
// (2.3 GB reserved) stays within a few MB resident through its steps and
// renders, and gives the same state and the same image bytes as a candle of
// the default capacity, on one thread and after flame_set_threads has
// replaced the planes (the render zeroes what it uses of them).
void test_reserved_memory_untouched(void **) {
#ifdef FLAME_POISON_SCRATCH
    skip();  // poisoning writes every element
#endif
    if (rss_kb() < 0) skip();
    const int32_t w = 256, h = 256;
    std::vector<uint8_t> a(static_cast<size_t>(w) * h * 4), b(a.size());
    flame_config cfg;
    flame_config_init(&cfg);
    cfg.preset = "candle";
    flame_t *small = nullptr, *big = nullptr;
    assert_ok(flame_create(&cfg, &small));
    const long before = rss_kb();
    cfg.max_particles = 1u << 22;
    assert_ok(flame_create(&cfg, &big));
    const long created = rss_kb();
    flame_camera cam;
    assert_ok(flame_default_camera(small, 1.0f, &cam));
    for (int threads : {1, 3}) {
        assert_ok(flame_set_threads(small, static_cast<uint32_t>(threads)));
        assert_ok(flame_set_threads(big, static_cast<uint32_t>(threads)));
        for (int s = 0; s < 24; ++s) {
            assert_ok(flame_step(small, 1.0 / 24.0));
            assert_ok(flame_step(big, 1.0 / 24.0));
            assert_ok(flame_render_rgba(small, &cam, a.data(), w, h, w * 4));
            assert_ok(flame_render_rgba(big, &cam, b.data(), w, h, w * 4));
            assert_memory_equal(a.data(), b.data(), a.size());
        }
    }
    uint64_t hs = 0, hb = 0;
    assert_ok(flame_state_hash(small, &hs));
    assert_ok(flame_state_hash(big, &hb));
    assert_true(hs == hb);
    assert_true(flame_particle_count(big) > 0);
    const long used = rss_kb();
    print_message("capacity 2^22: %ld KB resident after flame_create, %ld KB after 48 steps and renders\n",
                  created - before, used - before);
    // Zero-filled, the arrays took 2.3 GB; the planes of three workers are 3.3 MB.
    assert_true(created - before < 16 * 1024);
    assert_true(used - before < 32 * 1024);
    flame_destroy(big);
    flame_destroy(small);
}

// The counter itself works: creation allocates, and is counted.
void test_the_counter_counts(void **) {
    allocations = 0;
    counting = true;
    flame_t *f = nullptr;
    assert_ok(flame_create(nullptr, &f));
    assert_ok(flame_set_threads(f, 2));
    counting = false;
    assert_true(allocations.load() > 0);
    flame_destroy(f);
}

// The host's memory hooks (flame_config.mem_alloc, mem_free), counting:
// every block a flame keeps comes from them and goes back by flame_destroy;
// with them set, flame_create of a preset calls the C++ runtime's
// allocation functions not at all, and flame_set_threads(f, n) only for the
// n - 1 threads' own state (std::thread's); stepping and rendering call
// neither. An allocator that fails at its k-th call, for every k creation
// reaches: flame_create fails with FLAME_ERR_OUT_OF_MEMORY and gives back
// every block it had.
struct Hooked {
    long allocs = 0, frees = 0, fail_at = -1;
};

void *hooked_alloc(void *user, size_t size) {
    Hooked *h = static_cast<Hooked *>(user);
    if (h->fail_at >= 0 && h->allocs >= h->fail_at) return nullptr;
    ++h->allocs;
    return std::malloc(size);
}

void hooked_free(void *user, void *p) {
    ++static_cast<Hooked *>(user)->frees;
    std::free(p);
}

flame_result create_hooked(Hooked &h, const char *preset, const char *text, flame_t **f) {
    flame_config cfg;
    flame_config_init(&cfg);
    cfg.preset = preset;
    cfg.scene_text = text;
    cfg.mem_alloc = hooked_alloc;
    cfg.mem_free = hooked_free;
    cfg.mem_user = &h;
    return flame_create(&cfg, f);
}

void test_memory_hooks(void **) {
    flame_t *warm = nullptr;  // the presets are parsed once a process, not in a flame's memory
    assert_ok(flame_create(nullptr, &warm));
    flame_destroy(warm);
    for (const char *p : {"candle", "bonfire"}) {
        Hooked h;
        flame_t *f = nullptr;
        allocations = 0;
        counting = true;
        assert_ok(create_hooked(h, p, nullptr, &f));
        counting = false;
        const long runtime_create = allocations.load();
        const long hooked_create = h.allocs;
        allocations = 0;
        counting = true;
        assert_ok(flame_set_threads(f, 3));
        counting = false;
        const long runtime_threads = allocations.load();
        const long hooked_threads = h.allocs - hooked_create;
        const long before = h.allocs;
        std::vector<uint8_t> rgba(64 * 64 * 4);
        allocations = 0;
        counting = true;
        flame_camera cam;
        assert_ok(flame_default_camera(f, 1.0f, &cam));
        for (int s = 0; s < 12; ++s) {
            assert_ok(flame_step(f, 1.0 / 24.0));
            assert_ok(flame_render_rgba(f, &cam, rgba.data(), 64, 64, 64 * 4));
        }
        counting = false;
        print_message("%s: flame_create %ld blocks from the hooks, %ld from the runtime; "
                      "flame_set_threads(3) %ld and %ld\n",
                      p, hooked_create, runtime_create, hooked_threads, runtime_threads);
        assert_true(hooked_create > 10);
        assert_int_equal(runtime_create, 0);
        assert_true(hooked_threads > 0);
        assert_int_equal(runtime_threads, 2);
        assert_int_equal(h.allocs, before);
        assert_int_equal(allocations.load(), 0);
        // A failing call's message is the flame's too.
        assert_int_equal(flame_step(f, -1.0), FLAME_ERR_INVALID_ARGUMENT);
        assert_true(h.allocs > before);
        flame_destroy(f);
        assert_int_equal(h.frees, h.allocs);
    }
    // A scene text: the parse's own temporaries are the runtime's, the flame's all hooked.
    Hooked t;
    flame_t *f = nullptr;
    assert_ok(create_hooked(t, nullptr, "base = \"candle\"\n[params]\nvortex.count = 12\n", &f));
    assert_ok(flame_set_param(f, FLAME_PARAM_VORTEX_COUNT, 40));
    const long grown = t.allocs;
    assert_ok(flame_step(f, 1.0 / 24.0));
    assert_int_equal(t.allocs, grown);
    flame_destroy(f);
    assert_int_equal(t.frees, t.allocs);
    // Out of the host's memory at every allocation creation makes.
    Hooked all;
    assert_ok(create_hooked(all, "bonfire", nullptr, &f));
    flame_destroy(f);
    for (long k = 0; k < all.allocs; ++k) {
        Hooked h;
        h.fail_at = k;
        f = reinterpret_cast<flame_t *>(&h);
        assert_int_equal(create_hooked(h, "bonfire", nullptr, &f), FLAME_ERR_OUT_OF_MEMORY);
        assert_null(f);
        assert_int_equal(h.allocs, k);
        assert_int_equal(h.frees, h.allocs);
    }
    // One hook without the other is refused.
    flame_config cfg;
    flame_config_init(&cfg);
    cfg.mem_alloc = hooked_alloc;
    assert_int_equal(flame_create(&cfg, &f), FLAME_ERR_INVALID_ARGUMENT);
    assert_non_null(std::strstr(flame_last_error(nullptr), "mem_free"));
}

}  // namespace

int main() {
    const CMUnitTest tests[] = {
        cmocka_unit_test(test_the_counter_counts),
        cmocka_unit_test(test_memory_hooks),
        cmocka_unit_test(test_presets_allocate_nothing),
        cmocka_unit_test(test_exact_interaction_allocates_nothing),
        cmocka_unit_test(test_render_modes_allocate_nothing),
        cmocka_unit_test(test_reserved_memory_untouched),
    };
    return cmocka_run_group_tests(tests, nullptr, nullptr);
}
