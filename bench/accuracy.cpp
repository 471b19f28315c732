// make bench-accuracy: what accuracy costs in time (issue 3, "The study").
//
// For the candle, the bonfire and a large flame of about 10,000 particles,
// each knob (integrator x substep, interaction.theta, render.triangles K,
// render.samples) is varied one at a time from the preset's own settings, and
// each setting is measured against a reference run (RK4, a substep 16 times
// smaller than the preset's, the exact interaction, K = 64, 16 samples):
//   - cost: the median wall time, one thread, of a simulated second
//     (simulation knobs) or of one frame (render knobs);
//   - error: the RMS particle position error, particles compared by identity
//     at every frame, over the flame height; the mean absolute error of the
//     8-bit frames in 1/255 units and their PSNR.
// From the measured fronts it then searches, in order of estimated cost, the
// cheapest combination whose image error stays below 1/255 mean, and times it.
//
// The error runs (untimed) use up to --jobs threads, one flame per thread;
// every timing runs afterwards, alone, on one thread.
//
// Writes the CSV (--csv) and the whole of docs/accuracy.md (--md); the plot
// is bench/accuracy.gp over the CSV. The Makefile's bench-accuracy target runs
// both.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <sys/resource.h>
#include <unistd.h>

#include "camera.hpp"
#include "presets.hpp"
#include "render.hpp"
#include "simulation.hpp"

using namespace flame3d;

namespace {

constexpr double frame_dt = 1.0 / 24.0;  // 24 frames per second
constexpr uint64_t seed = 1;

double now_s() {
    using namespace std::chrono;
    return duration<double>(steady_clock::now().time_since_epoch()).count();
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string fmt(const char *f, ...) __attribute__((format(printf, 1, 2)));
std::string fmt(const char *f, ...) {
    char buf[1024];
    va_list ap;
    va_start(ap, f);
    std::vsnprintf(buf, sizeof buf, f, ap);
    va_end(ap);
    return buf;
}

// ---- settings -------------------------------------------------------------

struct SimSet {
    int integrator;
    double substep;
    double theta;
    bool operator==(const SimSet &o) const {
        return integrator == o.integrator && substep == o.substep && theta == o.theta;
    }
};

struct RenderSet {
    int K;
    int samples;
    bool operator==(const RenderSet &o) const { return K == o.K && samples == o.samples; }
};

const char *integrator_name(int i) { return i == 0 ? "Euler" : i == 1 ? "RK2" : "RK4"; }

std::string substep_label(double h) { return fmt("1/%.0f", 1.0 / h); }

std::string theta_label(double theta) { return theta == 0.0 ? "exact" : fmt("%.1f", theta); }

std::string sim_label(const SimSet &s) {
    return fmt("%s %s, theta %s", integrator_name(s.integrator), substep_label(s.substep).c_str(),
               theta_label(s.theta).c_str());
}

Scene with_sim(Scene s, const SimSet &set) {
    s.params[FLAME_PARAM_SIM_INTEGRATOR] = set.integrator;
    s.params[FLAME_PARAM_SIM_MAX_SUBSTEP] = set.substep;
    s.params[FLAME_PARAM_INTERACTION_THETA] = set.theta;
    return s;
}

// ---- error accumulators ---------------------------------------------------

// Squared position differences of the particles alive in both runs, pooled
// over particles and frames; the two halves of the horizon apart.
struct PosAcc {
    double sq[2] = {0, 0};
    uint64_t n[2] = {0, 0};
    void add(double d2, int half) { sq[half] += d2; ++n[half]; }
    double rms() const {
        const uint64_t m = n[0] + n[1];
        return m ? std::sqrt((sq[0] + sq[1]) / static_cast<double>(m)) : 0.0;
    }
    double rms_half(int h) const { return n[h] ? std::sqrt(sq[h] / static_cast<double>(n[h])) : 0.0; }
};

// The particles of a frame, by identity (a store keeps them oldest first, so
// in ascending identity within an emitter; the presets have one emitter).
struct Snap {
    std::vector<uint64_t> id;
    std::vector<double> x, y, z;
};

Snap snap_of(const Simulation &sim) {
    const ParticleStore &p = sim.particles();
    Snap s;
    s.id.assign(p.id.begin(), p.id.begin() + p.count);
    s.x.assign(p.x.begin(), p.x.begin() + p.count);
    s.y.assign(p.y.begin(), p.y.begin() + p.count);
    s.z.assign(p.z.begin(), p.z.begin() + p.count);
    return s;
}

// Add |a_k - b_k|^2 for every identity k alive in both.
void compare_positions(const Snap &a, const Snap &b, PosAcc &acc, int half) {
    size_t i = 0, j = 0;
    while (i < a.id.size() && j < b.id.size()) {
        if (a.id[i] < b.id[j]) {
            ++i;
        } else if (b.id[j] < a.id[i]) {
            ++j;
        } else {
            const double dx = a.x[i] - b.x[j], dy = a.y[i] - b.y[j], dz = a.z[i] - b.z[j];
            acc.add(dx * dx + dy * dy + dz * dz, half);
            ++i;
            ++j;
        }
    }
}

// Differences of 8-bit frames, R, G and B (alpha is their max), in 1/255.
struct ImgAcc {
    double abs = 0, sq = 0, worst = 0;
    uint64_t n = 0;
    // a and b hold `pixels` pixels, sa and sb bytes apart (4 = RGBA, 3 = RGB).
    void add(const uint8_t *a, int sa, const uint8_t *b, int sb, size_t pixels) {
        uint64_t s = 0, q = 0;
        for (size_t i = 0; i < pixels; ++i, a += sa, b += sb)
            for (int c = 0; c < 3; ++c) {
                const int d = static_cast<int>(a[c]) - static_cast<int>(b[c]);
                s += static_cast<uint64_t>(d < 0 ? -d : d);
                q += static_cast<uint64_t>(d * d);
            }
        abs += static_cast<double>(s);
        sq += static_cast<double>(q);
        n += pixels * 3;
        worst = std::max(worst, static_cast<double>(s) / static_cast<double>(pixels * 3));
    }
    double mae() const { return n ? abs / static_cast<double>(n) : 0.0; }
    double psnr() const {
        if (sq == 0.0) return INFINITY;
        return 10.0 * std::log10(255.0 * 255.0 / (sq / static_cast<double>(n)));
    }
};

// ---- rendering ------------------------------------------------------------

struct Renderer {
    int w;
    flame_camera cam;
    RenderScratch scratch;
    std::vector<uint8_t> buf;
    Renderer(const Scene &s, int width, uint32_t capacity)
        : w(width), scratch(capacity), buf(static_cast<size_t>(width) * static_cast<size_t>(width) * 4) {
        const CameraSpec &c = s.camera;
        const std::string bad =
            camera_look_at(cam, c.eye, c.target, c.up, c.fov_y_degrees, 1.0, c.z_near, c.z_far);
        if (!bad.empty()) {
            std::fprintf(stderr, "bench_accuracy: camera: %s\n", bad.c_str());
            std::exit(1);
        }
    }
    size_t pixels() const { return static_cast<size_t>(w) * static_cast<size_t>(w); }
    // Render sim with r (stored in sim's parameters) into buf.
    const uint8_t *draw(Simulation &sim, const RenderSet &r) {
        sim.set_param(FLAME_PARAM_RENDER_TRIANGLES, r.K);
        sim.set_param(FLAME_PARAM_RENDER_SAMPLES, r.samples);
        render_rgba(sim, cam, buf.data(), w, w, w * 4, scratch);
        return buf.data();
    }
    std::vector<uint8_t> copy(Simulation &sim, const RenderSet &r) {
        draw(sim, r);
        return buf;
    }
};

// ---- the flames -----------------------------------------------------------

struct FlameSpec {
    std::string name, about;
    Scene scene;
    uint32_t capacity;
    int frames;          // horizon, frames of 1/24 s from t = 0
    int image_from;      // first frame (1-based) counted in the image error
    int width;           // square image, pixels
    int snapshot_frame;  // the timing runs start from this frame's state
    double timing_interval;  // simulated seconds per timed repetition
    int reps;
    std::vector<SimSet> integrators;  // integrator x substep (theta: the preset's)
    std::vector<double> thetas;
    std::vector<int> Ks, samples;
    bool refcheck;  // also run RK4 at half the reference's substep
    int combo_cap;  // most combinations the search evaluates
};

// 10,000 live particles: the candle's emission scaled by 125 on a wider grid
// (bench_effects' big_scene), each particle living exactly 10 frames.
Scene large_scene() {
    Scene s = *preset_find("candle");
    s.name = "large";
    Params &p = s.params;
    p[FLAME_PARAM_EMIT_RATE] *= 125.0;
    p[FLAME_PARAM_EMIT_GRID] = 100;
    p[FLAME_PARAM_EMIT_SIZE] = 0.6;
    p[FLAME_PARAM_PARTICLE_LIFETIME_JITTER] = 0;
    p[FLAME_PARAM_INTERACTION_K] = 1e-5;
    s.vortex_region = {{-0.5, 0.0, -0.5}, {0.5, 1.5, 0.5}};
    return s;
}

std::vector<SimSet> integrator_grid(const std::vector<std::pair<int, double>> &list, double theta) {
    std::vector<SimSet> v;
    for (const auto &e : list) v.push_back({e.first, e.second, theta});
    return v;
}

std::vector<FlameSpec> flames(bool quick, int reps) {
    std::vector<FlameSpec> out;
    const std::vector<double> hs = {1.0 / 24, 1.0 / 48, 1.0 / 96, 1.0 / 192};
    for (const char *name : {"candle", "bonfire"}) {
        FlameSpec f;
        f.name = name;
        f.scene = *preset_find(name);
        f.about = fmt("the `%s` preset", name);
        f.capacity = 4096;
        f.frames = quick ? 48 : 240;
        f.image_from = 1;
        f.width = quick ? 256 : 512;
        f.snapshot_frame = 48;
        f.timing_interval = 1.0;
        f.reps = reps;
        std::vector<std::pair<int, double>> grid;
        for (int i = 0; i < 3; ++i)
            for (double h : hs) grid.push_back({i, h});
        f.integrators = integrator_grid(grid, f.scene.params[FLAME_PARAM_INTERACTION_THETA]);
        f.thetas = {0.0, 0.3, 0.5, 0.8, 1.2};
        f.Ks = {3, 5, 8, 10, 16, 32};
        f.samples = {1, 4, 16};
        f.refcheck = true;
        f.combo_cap = 40;
        out.push_back(f);
    }
    FlameSpec g;
    g.name = "large";
    g.scene = large_scene();
    g.about = "the candle with emit.rate x 125 (24,000 / s) on a 100 x 100 grid 0.6 wide, "
              "interaction.k = 1e-5, lifetime jitter 0, random vortices in a box 1 x 1.5 x 1";
    g.capacity = 16384;
    g.frames = quick ? 4 : 12;
    g.image_from = quick ? 3 : 10;
    g.width = quick ? 128 : 256;
    g.snapshot_frame = g.frames;
    g.timing_interval = frame_dt;
    g.reps = std::max(5, reps - 2);
    g.integrators = integrator_grid(
        quick ? std::vector<std::pair<int, double>>{{0, 1.0 / 24}, {1, 1.0 / 24}}
              : std::vector<std::pair<int, double>>{{0, 1.0 / 24}, {0, 1.0 / 48}, {0, 1.0 / 96},
                                                    {1, 1.0 / 24}, {1, 1.0 / 48}, {2, 1.0 / 24}},
        0.0);
    g.thetas = {0.0, 0.3, 0.5, 0.8, 1.2};
    g.Ks = {3, 5, 8, 10, 16, 32};
    g.samples = {1, 4, 16};
    g.refcheck = false;
    g.combo_cap = quick ? 3 : 16;
    out.push_back(g);
    return out;
}

// ---- results --------------------------------------------------------------

struct Row {
    std::string knob, curve, label;
    SimSet sim;
    RenderSet rs;
    bool preset = false;
    PosAcc pos, pos_alone;
    ImgAcc img, img_alone;
    bool has_pos_alone = true;
    double sim_cost = NAN;     // seconds per simulated second
    double render_cost = NAN;  // seconds per frame
    bool front_img = false, front_pos = false;
    double total_ms() const { return (sim_cost * frame_dt + render_cost) * 1e3; }
};

struct Combo {
    SimSet sim;
    RenderSet rs;
    double est_ms = 0;  // estimated from the one-knob timings
    PosAcc pos;
    ImgAcc img;
    bool evaluated = false;
    bool pass() const { return img.mae() < 1.0; }
};

struct FlameResult {
    FlameSpec spec;
    SimSet preset_sim{}, ref_sim{};
    RenderSet preset_rs{}, ref_rs{64, 16};
    std::vector<Row> rows;
    Row reference, refcheck;
    double height = 0;          // the 99th percentile of the reference's particle y
    double full_from = 0;       // time from which the flame is full (height sampled)
    uint32_t ref_particles = 0; // live particles at the end of the horizon
    double mean_particles = 0;  // over the frames of the image error
    std::vector<std::vector<uint8_t>> ref_frames;  // RGB, frames image_from .. frames
    std::vector<Snap> ref_snaps;                   // every frame
    std::unique_ptr<Simulation> snapshot;          // preset settings, snapshot_frame
    std::vector<Combo> combos;                     // evaluated, in order
    int chosen = -1;
    Row chosen_row;
    Row preset_retimed;  // the preset's settings, timed beside the chosen ones
    double error_wall_s = 0, search_wall_s = 0;
};

// ---- phase 1: errors, every knob setting in lockstep with the reference -----

void run_errors(FlameResult &R) {
    const double t_start = now_s();
    const FlameSpec &F = R.spec;
    const Params &p = F.scene.params;
    R.preset_sim = {static_cast<int>(p[FLAME_PARAM_SIM_INTEGRATOR]), p[FLAME_PARAM_SIM_MAX_SUBSTEP],
                    p[FLAME_PARAM_INTERACTION_THETA]};
    R.preset_rs = {static_cast<int>(p[FLAME_PARAM_RENDER_TRIANGLES]),
                   static_cast<int>(p[FLAME_PARAM_RENDER_SAMPLES])};
    R.ref_sim = {2, R.preset_sim.substep / 16.0, 0.0};
    const SimSet ps = R.preset_sim;
    const RenderSet prs = R.preset_rs;

    for (const SimSet &s : F.integrators) {
        Row r;
        r.knob = "integrator";
        r.curve = integrator_name(s.integrator);
        r.label = fmt("%s %s", integrator_name(s.integrator), substep_label(s.substep).c_str());
        r.sim = s;
        r.rs = prs;
        R.rows.push_back(r);
    }
    for (double th : F.thetas) {
        Row r;
        r.knob = "theta";
        r.curve = "theta";
        r.label = th == 0.0 ? "exact" : fmt("theta %.1f", th);
        r.sim = {ps.integrator, ps.substep, th};
        r.rs = prs;
        R.rows.push_back(r);
    }
    for (int K : F.Ks) {
        Row r;
        r.knob = "triangles";
        r.curve = "K";
        r.label = fmt("K = %d", K);
        r.sim = ps;
        r.rs = {K, prs.samples};
        r.has_pos_alone = false;
        R.rows.push_back(r);
    }
    for (int S : F.samples) {
        Row r;
        r.knob = "samples";
        r.curve = "samples";
        r.label = fmt("%d sample%s", S, S == 1 ? "" : "s");
        r.sim = ps;
        r.rs = {prs.K, S};
        r.has_pos_alone = false;
        R.rows.push_back(r);
    }
    for (Row &r : R.rows) r.preset = r.sim == ps && r.rs == prs;

    // One simulation per distinct simulation setting.
    std::vector<SimSet> keys;
    auto key_of = [&keys](const SimSet &s) {
        for (size_t i = 0; i < keys.size(); ++i)
            if (keys[i] == s) return i;
        keys.push_back(s);
        return keys.size() - 1;
    };
    const size_t preset_key = key_of(ps);
    std::vector<size_t> row_key;
    for (const Row &r : R.rows) row_key.push_back(key_of(r.sim));
    std::vector<std::unique_ptr<Simulation>> sims;
    for (const SimSet &k : keys)
        sims.push_back(std::make_unique<Simulation>(with_sim(F.scene, k), seed, F.capacity));
    Simulation ref(with_sim(F.scene, R.ref_sim), seed, F.capacity);
    std::unique_ptr<Simulation> check;
    if (F.refcheck)
        check = std::make_unique<Simulation>(
            with_sim(F.scene, {2, R.ref_sim.substep / 2.0, 0.0}), seed, F.capacity);
    std::vector<PosAcc> pos(keys.size());
    std::vector<ImgAcc> img(keys.size()), img_vs_refp(keys.size());

    Renderer rd(F.scene, F.width, F.capacity);
    const size_t px = rd.pixels();
    const double T_longest = p[FLAME_PARAM_PARTICLE_LIFETIME] *
                             (1.0 + 0.5 * p[FLAME_PARAM_PARTICLE_LIFETIME_JITTER]);
    R.full_from = T_longest;
    std::vector<double> ys;
    double particles_sum = 0;
    int image_frames = 0;
    for (int f = 1; f <= F.frames; ++f) {
        const int half = f <= F.frames / 2 ? 0 : 1;
        ref.step(frame_dt);
        if (check) check->step(frame_dt);
        for (auto &s : sims) s->step(frame_dt);

        R.ref_snaps.push_back(snap_of(ref));
        const Snap &rs = R.ref_snaps.back();
        if (ref.time() >= R.full_from - 1e-12) ys.insert(ys.end(), rs.y.begin(), rs.y.end());
        std::vector<Snap> ss;
        for (auto &s : sims) ss.push_back(snap_of(*s));
        for (size_t k = 0; k < keys.size(); ++k) compare_positions(ss[k], rs, pos[k], half);
        for (size_t i = 0; i < R.rows.size(); ++i)
            if (R.rows[i].knob == "theta")
                compare_positions(ss[row_key[i]], ss[preset_key], R.rows[i].pos_alone, half);
        if (check) compare_positions(snap_of(*check), rs, R.refcheck.pos, half);

        if (f % 60 == 0 || F.frames <= 24)
            std::fprintf(stderr, "  %s: frame %d of %d (%.0f s)\n", F.name.c_str(), f, F.frames,
                         now_s() - t_start);
        if (f == F.snapshot_frame) R.snapshot = std::make_unique<Simulation>(*sims[preset_key]);
        if (f < F.image_from) continue;

        // The reference frame, kept (RGB) for the search of phase 3.
        const uint8_t *ri = rd.draw(ref, R.ref_rs);
        std::vector<uint8_t> rgb(px * 3);
        for (size_t i = 0; i < px; ++i) std::memcpy(&rgb[3 * i], ri + 4 * i, 3);
        R.ref_frames.push_back(std::move(rgb));
        const uint8_t *refimg = R.ref_frames.back().data();
        particles_sum += ref.particles().count;
        ++image_frames;
        // The reference's particles at the preset's render settings: the
        // simulation knobs' own image error.
        const std::vector<uint8_t> refp = rd.copy(ref, prs);
        Simulation &pre = *sims[preset_key];
        const std::vector<uint8_t> prep = rd.copy(pre, prs);
        for (size_t k = 0; k < keys.size(); ++k) {
            const uint8_t *a = k == preset_key ? prep.data() : rd.draw(*sims[k], prs);
            img[k].add(a, 4, refimg, 3, px);
            img_vs_refp[k].add(a, 4, refp.data(), 4, px);
            for (size_t i = 0; i < R.rows.size(); ++i)
                if (row_key[i] == k && R.rows[i].knob == "theta")
                    R.rows[i].img_alone.add(a, 4, prep.data(), 4, px);
        }
        if (check) R.refcheck.img_alone.add(rd.draw(*check, prs), 4, refp.data(), 4, px);
        // Render knobs on the preset's particles; alone: against the same
        // particles with only that knob at its reference value.
        const std::vector<uint8_t> base_K = rd.copy(pre, {R.ref_rs.K, prs.samples});
        const std::vector<uint8_t> base_S = rd.copy(pre, {prs.K, R.ref_rs.samples});
        for (Row &r : R.rows) {
            if (r.knob != "triangles" && r.knob != "samples") continue;
            const uint8_t *a = r.rs == prs ? prep.data()
                               : r.rs.K == prs.K && r.rs.samples == R.ref_rs.samples ? base_S.data()
                                                                                    : rd.draw(pre, r.rs);
            r.img.add(a, 4, refimg, 3, px);
            r.img_alone.add(a, 4, (r.knob == "triangles" ? base_K : base_S).data(), 4, px);
        }
    }
    for (size_t i = 0; i < R.rows.size(); ++i) {
        Row &r = R.rows[i];
        const size_t k = row_key[i];
        r.pos = pos[k];
        if (r.knob == "integrator") {
            r.pos_alone = pos[k];
            r.img = img[k];
            r.img_alone = img_vs_refp[k];
        } else if (r.knob == "theta") {
            r.img = img[k];
        } else {
            r.pos = pos[preset_key];
        }
    }
    R.ref_particles = ref.particles().count;
    R.mean_particles = image_frames ? particles_sum / image_frames : 0;
    if (ys.empty()) {  // never full within the horizon: the last frame
        const Snap &last = R.ref_snaps.back();
        ys = last.y;
    }
    if (!ys.empty()) {
        const size_t q = static_cast<size_t>(0.99 * static_cast<double>(ys.size() - 1));
        std::nth_element(ys.begin(), ys.begin() + static_cast<std::ptrdiff_t>(q), ys.end());
        R.height = ys[q];
    }
    R.reference.label = "reference";
    R.reference.sim = R.ref_sim;
    R.reference.rs = R.ref_rs;
    R.refcheck.label = "RK4 " + substep_label(R.ref_sim.substep / 2.0);
    R.error_wall_s = now_s() - t_start;
}

// ---- phase 2: timings, alone, one thread ------------------------------------

// One repetition of a simulation setting: from a copy of the snapshot, step
// frames of 1/24 s for `interval` simulated seconds; seconds per simulated s.
double sim_rep(const Simulation &snapshot, const SimSet &s, double interval) {
    const int steps = std::max(1, static_cast<int>(std::lround(interval / frame_dt)));
    Simulation c = snapshot;
    c.set_param(FLAME_PARAM_SIM_INTEGRATOR, s.integrator);
    c.set_param(FLAME_PARAM_SIM_MAX_SUBSTEP, s.substep);
    c.set_param(FLAME_PARAM_INTERACTION_THETA, s.theta);
    const double t0 = now_s();
    for (int i = 0; i < steps; ++i) c.step(frame_dt);
    return (now_s() - t0) / (steps * frame_dt);
}

// One repetition of a render setting: `frames` renders of the snapshot;
// seconds per frame.
double render_rep(Simulation &sim, Renderer &rd, const RenderSet &r, int frames) {
    rd.draw(sim, r);  // the settings in place, the caches warm
    const double t0 = now_s();
    for (int i = 0; i < frames; ++i) rd.draw(sim, r);
    return (now_s() - t0) / frames;
}

// Time every distinct setting of rows (and extra), interleaved: repetition r of
// every setting, then repetition r + 1, so that a slow spell of the machine
// falls on all settings alike instead of on a few. A render repetition draws
// enough frames to last about 50 ms. Medians into the rows.
void time_rows(const FlameSpec &F, const Simulation &snapshot, std::vector<Row *> rows) {
    std::vector<SimSet> sims;
    std::vector<RenderSet> renders;
    for (const Row *r : rows) {
        if (std::find(sims.begin(), sims.end(), r->sim) == sims.end()) sims.push_back(r->sim);
        if (std::find(renders.begin(), renders.end(), r->rs) == renders.end()) renders.push_back(r->rs);
    }
    Renderer rd(F.scene, F.width, F.capacity);
    Simulation still = snapshot;
    std::vector<int> frames;
    for (const RenderSet &r : renders) {
        const double once = render_rep(still, rd, r, 1);
        frames.push_back(std::max(1, static_cast<int>(0.05 / std::max(once, 1e-6))));
    }
    std::vector<std::vector<double>> ts(sims.size()), tr(renders.size());
    for (int rep = 0; rep < F.reps; ++rep) {
        for (size_t i = 0; i < sims.size(); ++i) ts[i].push_back(sim_rep(snapshot, sims[i], F.timing_interval));
        for (size_t i = 0; i < renders.size(); ++i) tr[i].push_back(render_rep(still, rd, renders[i], frames[i]));
    }
    for (Row *r : rows) {
        r->sim_cost = median(ts[static_cast<size_t>(std::find(sims.begin(), sims.end(), r->sim) - sims.begin())]);
        r->render_cost =
            median(tr[static_cast<size_t>(std::find(renders.begin(), renders.end(), r->rs) - renders.begin())]);
    }
}

void run_timings(FlameResult &R, bool time_reference) {
    std::vector<Row *> rows;
    for (Row &r : R.rows) rows.push_back(&r);
    if (time_reference) rows.push_back(&R.reference);
    const double t0 = now_s();
    time_rows(R.spec, *R.snapshot, rows);
    for (const Row *r : rows)
        std::fprintf(stderr, "  %s %-12s %9.3f ms per simulated s, %8.3f ms per frame\n", R.spec.name.c_str(),
                     r->label.c_str(), r->sim_cost * 1e3, r->render_cost * 1e3);
    std::fprintf(stderr, "  %s: timings in %.1f s\n", R.spec.name.c_str(), now_s() - t0);
}

void time_chosen(FlameResult &R) {
    if (R.chosen < 0) return;
    const FlameSpec &F = R.spec;
    const Combo &c = R.combos[static_cast<size_t>(R.chosen)];
    Row &r = R.chosen_row;
    r.knob = "chosen";
    r.curve = "chosen";
    r.sim = c.sim;
    r.rs = c.rs;
    r.label = fmt("%s %s theta %s K = %d %d sample%s", integrator_name(c.sim.integrator),
                  substep_label(c.sim.substep).c_str(), theta_label(c.sim.theta).c_str(), c.rs.K,
                  c.rs.samples, c.rs.samples == 1 ? "" : "s");
    r.pos = c.pos;
    r.img = c.img;
    r.preset = c.sim == R.preset_sim && c.rs == R.preset_rs;
    // Timed side by side with the preset's settings, interleaved like the rest.
    Row pre;
    pre.sim = R.preset_sim;
    pre.rs = R.preset_rs;
    time_rows(F, *R.snapshot, {&r, &pre});
    R.preset_retimed = pre;
}

// ---- Pareto fronts ----------------------------------------------------------

// flags[i]: no other point is as cheap and as accurate and better in one.
std::vector<bool> pareto(const std::vector<double> &cost, const std::vector<double> &err) {
    std::vector<bool> on(cost.size(), true);
    for (size_t i = 0; i < cost.size(); ++i)
        for (size_t j = 0; j < cost.size(); ++j)
            if (cost[j] <= cost[i] && err[j] <= err[i] && (cost[j] < cost[i] || err[j] < err[i]))
                on[i] = false;
    return on;
}

void mark_fronts(FlameResult &R) {
    std::vector<double> c, e;
    for (const Row &r : R.rows) {
        c.push_back(r.total_ms());
        e.push_back(r.img.mae());
    }
    std::vector<bool> f = pareto(c, e);
    for (size_t i = 0; i < R.rows.size(); ++i) R.rows[i].front_img = f[i];
    std::vector<size_t> idx;
    c.clear();
    e.clear();
    for (size_t i = 0; i < R.rows.size(); ++i)
        if (R.rows[i].knob == "integrator" || R.rows[i].knob == "theta") {
            idx.push_back(i);
            c.push_back(R.rows[i].sim_cost);
            e.push_back(R.rows[i].pos.rms());
        }
    f = pareto(c, e);
    for (size_t i = 0; i < idx.size(); ++i) R.rows[idx[i]].front_pos = f[i];
}

// ---- phase 3: the cheapest combination below 1/255 ---------------------------

// The rows of one knob on its own front: cost (simulation or render) against
// its own error (position for the simulation knobs, image for the render
// knobs), each "alone" except the integrator's, which is its own.
std::vector<const Row *> front_rows(const FlameResult &R, const std::string &knob) {
    std::vector<const Row *> rows;
    std::vector<double> c, e;
    for (const Row &r : R.rows)
        if (r.knob == knob) {
            const bool sim = knob == "integrator" || knob == "theta";
            rows.push_back(&r);
            c.push_back(sim ? r.sim_cost : r.render_cost);
            e.push_back(knob == "integrator" ? r.pos.rms() : sim ? r.pos_alone.rms() : r.img_alone.mae());
        }
    const std::vector<bool> f = pareto(c, e);
    std::vector<const Row *> out;
    for (size_t i = 0; i < rows.size(); ++i)
        if (f[i]) out.push_back(rows[i]);
    return out;
}

void evaluate(const FlameResult &R, Combo &c) {
    const FlameSpec &F = R.spec;
    Simulation sim(with_sim(F.scene, c.sim), seed, F.capacity);
    Renderer rd(F.scene, F.width, F.capacity);
    size_t frame = 0;
    for (int f = 1; f <= F.frames; ++f) {
        sim.step(frame_dt);
        compare_positions(snap_of(sim), R.ref_snaps[static_cast<size_t>(f - 1)], c.pos,
                          f <= F.frames / 2 ? 0 : 1);
        if (f < F.image_from) continue;
        c.img.add(rd.draw(sim, c.rs), 4, R.ref_frames[frame++].data(), 3, rd.pixels());
    }
    c.evaluated = true;
}

// Simulation options: the integrator x substep settings on their front times
// the theta settings on theirs, at an estimated cost (the integrator's time
// scaled by theta's over the preset's: the interaction's share). Render
// options: every K times every sample count, the K row's render time scaled by
// the samples row's over the preset's. For each render option in order of
// estimated render time: first the most accurate simulation option (the
// integrator with the least position error, exact interaction); if even that
// fails, no simulation option can rescue this render option (assuming a more
// accurate simulation does not make the image worse) and it is dropped; else
// the simulation options are run in order of estimated cost until one passes.
// The search ends when a render option alone costs more than the best pass.
void run_search(FlameResult &R) {
    const double t0 = now_s();
    const Row *preset = nullptr;
    for (const Row &r : R.rows)
        if (r.preset) preset = &r;
    struct Opt {
        SimSet sim;
        double cost;  // seconds per simulated second
    };
    std::vector<Opt> sims;
    const Row *most = nullptr;
    for (const Row *i : front_rows(R, "integrator")) {
        if (!most || i->pos.rms() < most->pos.rms()) most = i;
        for (const Row *t : front_rows(R, "theta"))
            sims.push_back({{i->sim.integrator, i->sim.substep, t->sim.theta},
                            i->sim_cost * t->sim_cost / preset->sim_cost});
    }
    std::stable_sort(sims.begin(), sims.end(), [](const Opt &a, const Opt &b) { return a.cost < b.cost; });
    const SimSet best_sim{most->sim.integrator, most->sim.substep, 0.0};
    double best_sim_cost = most->sim_cost;
    for (const Opt &o : sims)
        if (o.sim == best_sim) best_sim_cost = o.cost;
    struct ROpt {
        RenderSet rs;
        double cost;  // seconds per frame
    };
    std::vector<ROpt> renders;
    for (const Row &k : R.rows)
        if (k.knob == "triangles")
            for (const Row &sm : R.rows)
                if (sm.knob == "samples")
                    renders.push_back({{k.rs.K, sm.rs.samples}, k.render_cost * sm.render_cost / preset->render_cost});
    std::stable_sort(renders.begin(), renders.end(), [](const ROpt &a, const ROpt &b) { return a.cost < b.cost; });
    auto total_ms = [](double sim_cost, double render_cost) { return (sim_cost * frame_dt + render_cost) * 1e3; };
    double best = INFINITY;
    auto run = [&](const SimSet &s, const ROpt &r, double sim_cost) -> bool {
        for (const Combo &c : R.combos)
            if (c.sim == s && c.rs == r.rs) return c.pass();
        if (static_cast<int>(R.combos.size()) >= R.spec.combo_cap) return false;
        Combo c;
        c.sim = s;
        c.rs = r.rs;
        c.est_ms = total_ms(sim_cost, r.cost);
        evaluate(R, c);
        R.combos.push_back(c);
        std::fprintf(stderr, "  %s search: %s, K %d, %d samples: est %.3f ms, MAE %.3f\n", R.spec.name.c_str(),
                     sim_label(s).c_str(), r.rs.K, r.rs.samples, c.est_ms, c.img.mae());
        if (c.pass() && c.est_ms < best) {
            best = c.est_ms;
            R.chosen = static_cast<int>(R.combos.size() - 1);
        }
        return c.pass();
    };
    for (const ROpt &r : renders) {
        if (r.cost * 1e3 >= best || static_cast<int>(R.combos.size()) >= R.spec.combo_cap) break;
        if (total_ms(sims.front().cost, r.cost) >= best) continue;
        if (!run(best_sim, r, best_sim_cost)) continue;
        for (const Opt &o : sims) {
            if (total_ms(o.cost, r.cost) >= best) break;
            if (run(o.sim, r, o.cost)) break;
        }
    }
    if (R.chosen < 0 && !R.combos.empty()) {  // none passed: the most accurate tried
        size_t b = 0;
        for (size_t i = 1; i < R.combos.size(); ++i)
            if (R.combos[i].img.mae() < R.combos[b].img.mae()) b = i;
        R.chosen = static_cast<int>(b);
    }
    R.search_wall_s = now_s() - t0;
}

// ---- why the higher orders do not pay in a flame ------------------------------

// RMS position error (over particle-frames) of each integrator and substep
// against RK4 at 1/384 s on variants of the candle that remove one suspect at
// a time: the interaction, random vortex rebirths, births and deaths.
struct OrderStudy {
    struct Variant {
        std::string name;
        double err[3][4];
    };
    std::vector<Variant> variants;
    const double hs[4] = {1.0 / 24, 1.0 / 48, 1.0 / 96, 1.0 / 192};
    int frames = 72;
    double wall_s = 0;
};

void run_order_study(OrderStudy &O) {
    const double t0 = now_s();
    const Scene candle = *preset_find("candle");
    const SimSet ref{2, 1.0 / 384, 0.0};
    auto no_rebirth = [](Scene s) {
        s.params[FLAME_PARAM_VORTEX_LIFETIME_MIN] = 1e5;
        s.params[FLAME_PARAM_VORTEX_LIFETIME_MAX] = 1e5;
        return s;
    };
    auto no_interaction = [](Scene s) {
        s.effects &= ~uint32_t{FLAME_EFFECT_INTERACTION};
        return s;
    };
    // Runs from t = 0 for O.frames frames.
    auto from_zero = [&](const std::string &name, const Scene &s) {
        OrderStudy::Variant v;
        v.name = name;
        std::vector<Snap> r;
        Simulation rs(with_sim(s, ref), seed, 4096);
        for (int f = 0; f < O.frames; ++f) {
            rs.step(frame_dt);
            r.push_back(snap_of(rs));
        }
        for (int i = 0; i < 3; ++i)
            for (int k = 0; k < 4; ++k) {
                Simulation a(with_sim(s, {i, O.hs[k], 0.0}), seed, 4096);
                PosAcc acc;
                for (int f = 0; f < O.frames; ++f) {
                    a.step(frame_dt);
                    compare_positions(snap_of(a), r[static_cast<size_t>(f)], acc, 0);
                }
                v.err[i][k] = acc.rms();
            }
        O.variants.push_back(v);
    };
    from_zero("the candle as it is", candle);
    from_zero("no vortex rebirth", no_rebirth(candle));
    from_zero("no interaction", no_interaction(candle));
    from_zero("no interaction, no vortex rebirth", no_interaction(no_rebirth(candle)));
    // The interaction on, but no birth or death inside the window: particles
    // that live 100 s, emission stopped after 13 frames, weak buoyancy so
    // that they stay among the vortices; every run starts from the
    // reference's state at that time and runs 12 frames.
    {
        Scene s = no_rebirth(candle);
        s.params[FLAME_PARAM_PARTICLE_LIFETIME] = 100;
        s.params[FLAME_PARAM_PARTICLE_LIFETIME_JITTER] = 0;
        s.params[FLAME_PARAM_BUOYANCY_K] = 0.05;
        Simulation start(with_sim(s, ref), seed, 4096);
        for (int f = 0; f < 12; ++f) start.step(frame_dt);
        start.set_param(FLAME_PARAM_EMIT_RATE, 0.0);
        start.step(frame_dt);
        OrderStudy::Variant v;
        v.name = fmt("interaction on, no birth, death or rebirth (%u particles, 12 frames)",
                     start.particles().count);
        std::vector<Snap> r;
        Simulation rs = start;
        for (int f = 0; f < 12; ++f) {
            rs.step(frame_dt);
            r.push_back(snap_of(rs));
        }
        for (int i = 0; i < 3; ++i)
            for (int k = 0; k < 4; ++k) {
                Simulation a = start;
                a.set_param(FLAME_PARAM_SIM_INTEGRATOR, i);
                a.set_param(FLAME_PARAM_SIM_MAX_SUBSTEP, O.hs[k]);
                PosAcc acc;
                for (int f = 0; f < 12; ++f) {
                    a.step(frame_dt);
                    compare_positions(snap_of(a), r[static_cast<size_t>(f)], acc, 0);
                }
                v.err[i][k] = acc.rms();
            }
        O.variants.push_back(v);
    }
    O.wall_s = now_s() - t0;
}

// Run fn(i) for i in [0, n) on `jobs` threads, whole items per thread.
void parallel(size_t n, int jobs, const std::function<void(size_t)> &fn) {
    std::mutex m;
    size_t next = 0;
    std::vector<std::thread> pool;
    for (int j = 0; j < std::max(1, jobs); ++j)
        pool.emplace_back([&]() {
            for (;;) {
                size_t i;
                {
                    std::lock_guard<std::mutex> lock(m);
                    if (next >= n) return;
                    i = next++;
                }
                fn(i);
            }
        });
    for (auto &t : pool) t.join();
}

// ---- output -----------------------------------------------------------------

std::string machine() {
    std::string model;
    if (FILE *p = popen("lscpu 2>/dev/null", "r")) {
        char line[512];
        while (std::fgets(line, sizeof line, p))
            if (std::strncmp(line, "Model name:", 11) == 0) {
                const char *v = line + 11;
                while (*v == ' ' || *v == '\t') ++v;
                model = v;
                while (!model.empty() && (model.back() == '\n' || model.back() == ' ')) model.pop_back();
            }
        pclose(p);
    }
    if (model.empty()) model = "unknown CPU";
    return fmt("%s, %u cores (lscpu; std::thread::hardware_concurrency)", model.c_str(),
               std::thread::hardware_concurrency());
}

// What the whole machine and this process have used, to tell how loaded the
// machine was by others while the timings ran.
struct CpuSample {
    double wall = 0, busy = NAN, steal = NAN, self = 0;  // seconds
};

CpuSample cpu_sample() {
    CpuSample c;
    c.wall = now_s();
    if (FILE *f = std::fopen("/proc/stat", "r")) {
        unsigned long long v[8] = {0, 0, 0, 0, 0, 0, 0, 0};
        if (std::fscanf(f, "cpu %llu %llu %llu %llu %llu %llu %llu %llu", &v[0], &v[1], &v[2], &v[3], &v[4],
                        &v[5], &v[6], &v[7]) == 8) {
            const double hz = static_cast<double>(sysconf(_SC_CLK_TCK));
            c.busy = static_cast<double>(v[0] + v[1] + v[2] + v[5] + v[6]) / hz;
            c.steal = static_cast<double>(v[7]) / hz;
        }
        std::fclose(f);
    }
    rusage u;
    getrusage(RUSAGE_SELF, &u);
    c.self = static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
             1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
    return c;
}

// Cores' worth of CPU used by other processes between two samples.
double others_cores(const CpuSample &a, const CpuSample &b) {
    return ((b.busy - a.busy) - (b.self - a.self)) / (b.wall - a.wall);
}

std::string num(double v, const char *f = "%.3g") {
    if (std::isnan(v)) return "";
    if (std::isinf(v)) return "inf";
    return fmt(f, v);
}

void write_csv(const std::string &path, const std::vector<FlameResult> &res) {
    FILE *o = std::fopen(path.c_str(), "w");
    if (!o) {
        std::fprintf(stderr, "bench_accuracy: cannot write %s\n", path.c_str());
        std::exit(1);
    }
    std::fprintf(o, "flame,knob,curve,setting,integrator,substep_s,theta,K,samples,sim_ms_per_sim_s,"
                    "render_ms_per_frame,total_ms_per_frame,pos_rms_over_height,pos_rms_alone,"
                    "pos_first_half,pos_second_half,img_mae,img_psnr_db,img_mae_alone,"
                    "img_mae_worst_frame,front_image,front_position,preset\n");
    auto line = [o](const FlameResult &R, const Row &r) {
        const double H = R.height;
        std::fprintf(o, "%s,%s,%s,%s,%d,%.9g,%.3g,%d,%d,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%d,%d,%d\n",
                     R.spec.name.c_str(), r.knob.c_str(), r.curve.c_str(), r.label.c_str(),
                     r.sim.integrator, r.sim.substep, r.sim.theta, r.rs.K, r.rs.samples,
                     num(r.sim_cost * 1e3, "%.6g").c_str(), num(r.render_cost * 1e3, "%.6g").c_str(),
                     num(r.total_ms(), "%.6g").c_str(), num(r.pos.rms() / H, "%.6g").c_str(),
                     r.has_pos_alone ? num(r.pos_alone.rms() / H, "%.6g").c_str() : "",
                     num(r.pos.rms_half(0) / H, "%.6g").c_str(), num(r.pos.rms_half(1) / H, "%.6g").c_str(),
                     num(r.img.mae(), "%.6g").c_str(), num(r.img.psnr(), "%.6g").c_str(),
                     r.knob == "chosen" || r.knob == "reference" ? "" : num(r.img_alone.mae(), "%.6g").c_str(),
                     num(r.img.worst, "%.6g").c_str(), r.front_img, r.front_pos, r.preset);
    };
    for (const FlameResult &R : res) {
        for (const Row &r : R.rows) line(R, r);
        Row ref = R.reference;
        ref.knob = ref.curve = "reference";
        line(R, ref);
        if (R.chosen >= 0) line(R, R.chosen_row);
    }
    std::fclose(o);
}

struct Doc {
    std::string s;
    void operator()(const std::string &t) { s += t; }
};

std::string md_row_sim(const FlameResult &R, const Row &r) {
    const double H = R.height;
    return fmt("| %s%s | %s | %s | %s | %s | %s | %s | %s | %s |\n", r.label.c_str(),
               r.preset ? " (preset)" : "", num(r.sim_cost * 1e3, "%.3f").c_str(),
               num(r.total_ms(), "%.2f").c_str(), num(r.pos.rms() / H, "%.2e").c_str(),
               num(r.pos_alone.rms() / H, "%.2e").c_str(), num(r.img.mae(), "%.3f").c_str(),
               num(r.img.psnr(), "%.1f").c_str(), num(r.img_alone.mae(), "%.3f").c_str(),
               r.front_img && r.front_pos ? "image, position" : r.front_img ? "image" : r.front_pos ? "position" : "");
}

std::string md_row_render(const FlameResult &R, const Row &r) {
    const double H = R.height;
    return fmt("| %s%s | %s | %s | %s | %s | %s | %s | %s |\n", r.label.c_str(), r.preset ? " (preset)" : "",
               num(r.render_cost * 1e3, "%.2f").c_str(), num(r.total_ms(), "%.2f").c_str(),
               num(r.pos.rms() / H, "%.2e").c_str(), num(r.img.mae(), "%.3f").c_str(),
               num(r.img.psnr(), "%.1f").c_str(), num(r.img_alone.mae(), "%.3f").c_str(),
               r.front_img ? "image" : "");
}

const Row *find_row(const FlameResult &R, const std::string &knob, const std::function<bool(const Row &)> &p) {
    for (const Row &r : R.rows)
        if (r.knob == knob && p(r)) return &r;
    return nullptr;
}

// log2 of the position error ratio between a substep and half of it.
std::string orders(const FlameResult &R, int integrator) {
    std::vector<const Row *> v;
    for (const Row &r : R.rows)
        if (r.knob == "integrator" && r.sim.integrator == integrator) v.push_back(&r);
    std::string s;
    for (size_t i = 0; i + 1 < v.size(); ++i) {
        if (v[i + 1]->sim.substep * 2 != v[i]->sim.substep) continue;
        s += fmt("%s%.2f", s.empty() ? "" : ", ", std::log2(v[i]->pos.rms() / v[i + 1]->pos.rms()));
    }
    return s.empty() ? "-" : s;
}

std::string date_utc() {
    const std::time_t t = std::time(nullptr);
    char b[64];
    std::strftime(b, sizeof b, "%Y-%m-%d %H:%M UTC", std::gmtime(&t));
    return b;
}

void write_md(const std::string &path, const std::vector<FlameResult> &res, const OrderStudy &O,
              const std::string &command, double wall_s, double others, double stolen, bool quick,
              int jobs) {
    Doc d;
    d("# What accuracy costs\n\n");
    d("<!-- Written by bench/accuracy.cpp (make bench-accuracy): edit the program, not this file. -->\n\n");
    if (quick) d("**QUICK RUN (--quick): short horizons and small images, for testing the program only. "
                 "These are not the study's numbers.**\n\n");
    d("Every knob that trades accuracy for time, measured on this machine: for each setting, what a "
      "simulated second or a frame costs, and how far its particles and its frames are from a reference "
      "run. The plot is `docs/accuracy.png` (made by `bench/accuracy.gp` from `docs/accuracy.csv`).\n\n");
    d("![error against time](accuracy.png)\n\n");
    d(fmt("- Machine: %s.\n", machine().c_str()));
    d(fmt("- Date: %s.\n", date_utc().c_str()));
    d(fmt("- Command: `make bench-accuracy`, which builds and runs `%s`, then `gnuplot bench/accuracy.gp`.\n",
          command.c_str()));
    d(fmt("- The program ran for %.0f s: errors %s, timings alone on one thread, then the search.\n", wall_s,
          jobs > 1 ? fmt("on %d threads, one flame per thread (untimed)", jobs).c_str() : "on one thread"));
    d(fmt("- While the timings ran, other processes used %.2f cores on average and the hypervisor took "
          "(steal) %.2f cores (/proc/stat, less this process's own time). The machine is shared and virtual: "
          "a busy neighbour slows a timing, so each figure is the median of several repetitions, and the "
          "repetitions of all the settings of a flame are interleaved (repetition 1 of every setting, then "
          "repetition 2, ...) so that a slow spell falls on all of them alike. Between runs of this program "
          "on this machine the same setting has been timed up to about 40%% apart; the ratios between the "
          "settings of one run are firmer than the absolute figures.\n\n", others, stolen));
    d("In short:\n\n");
    for (const FlameResult &R : res) {
        const Row *pre = find_row(R, "integrator", [](const Row &r) { return r.preset; });
        if (!pre || R.chosen < 0) continue;
        const Row &c = R.chosen_row;
        d(fmt("- **%s**: the preset's settings cost %.2f ms per frame (simulating 1/24 s + rendering) and are "
              "%.2f / 255 from the reference (position RMS %.1f%% of the flame's height); the cheapest "
              "combination found below 1/255, %s, costs %.2f ms per frame for %.2f / 255 (%.2f%%).\n",
              R.spec.name.c_str(), pre->total_ms(), pre->img.mae(), 100 * pre->pos.rms() / R.height,
              c.label.c_str(), c.total_ms(), c.img.mae(), 100 * c.pos.rms() / R.height));
    }
    d("\n");

    d("## What is measured\n\n");
    d("**Knobs, one at a time.** Each setting differs from the preset's own settings in one knob only:\n"
      "`sim.integrator` x `sim.max_substep` (Euler, RK2 = midpoint, RK4 at substeps 1/24, 1/48, 1/96 and "
      "1/192 s), `interaction.theta` (0 = the exact all-pairs sum, else Barnes-Hut: 0.3, 0.5, 0.8, 1.2), "
      "`render.triangles` K (3, 5, 8, 10, 16, 32) and `render.samples` (1, 4, 16). The preset's own "
      "setting appears in every table of its flame, marked (preset). Own settings:");
    for (const FlameResult &R : res)
        d(fmt(" %s %s, K = %d, %d sample%s;", R.spec.name.c_str(), sim_label(R.preset_sim).c_str(),
              R.preset_rs.K, R.preset_rs.samples, R.preset_rs.samples == 1 ? "" : "s"));
    d(" the large flame has the candle's.\n\n");
    d("**Reference.** RK4 at a substep 16 times smaller than the preset's (1/384 s), the exact interaction, "
      "K = 64 and 16 samples per pixel, same seed (1), same scene. The random draws are keyed by identity "
      "(docs/model.md section 1), so every run has the same vortices and the same particles, born at the same "
      "times and places and living as long: the runs differ only by the knob.\n\n");
    d("**Cost.** Median wall time (`std::chrono::steady_clock`) over several repetitions on one thread, "
      "with nothing else of this program running. A simulation setting is timed from the same state (the "
      "preset's run at the snapshot frame below, copied for each repetition) stepping frames of 1/24 s; the "
      "figure is per simulated second. A render setting is timed rendering that state, after one untimed "
      "render; the figure is per frame. *Total per frame* = simulation per second / 24 + render per frame: "
      "what one frame of a 24 fps animation costs with that setting, the axis of the plot's top row.\n\n");
    d("**Position error.** At every frame, each particle alive in both runs (matched by `ParticleStore::id`) "
      "adds its squared distance to its reference twin; the figure is the root of the mean over all "
      "particle-frames, divided by the flame height H (the 99th percentile of the reference's particle y "
      "over its frames once the flame is full, i.e. from one longest lifetime on). Since a particle is born "
      "at the same exact time and place in both runs, this is each particle's error over its own life, from "
      "its birth. *Alone* is the error against the run that differs only in this knob (for the integrator: "
      "the reference's simulation; for theta: the preset's exact interaction at the same integrator); render "
      "knobs do not move particles, so their position error is the preset simulation's.\n\n");
    d("**Image error.** Each frame is rendered to 8-bit RGBA (`render_rgba`) and compared with the "
      "reference's frame over R, G and B: the mean absolute error in 1/255 units (MAE, the mean over the "
      "frames of the horizon), the worst frame's MAE, and the PSNR of the pooled squared error, "
      "10 log10(255^2 / MSE). A simulation setting is rendered at the preset's K and samples, so its image "
      "error includes the preset's render error; *alone* compares with the reference's particles rendered "
      "the same way. A render setting is rendered on the preset's particles; *alone* compares with those "
      "particles rendered with only that knob at its reference value (K = 64, or 16 samples). A render "
      "error depends on the particles it draws (where splats pile up the sum saturates to white and hides "
      "the polygons' edges), so *alone* is a guide: the search below measures each combination as a "
      "whole.\n\n");

    d("## The horizons, and why the figures mean what they claim\n\n");
    d("| flame | what it is | horizon | image frames | image | height H | live particles | timing snapshot |\n"
      "|---|---|---|---|---|---|---|---|\n");
    for (const FlameResult &R : res) {
        const FlameSpec &F = R.spec;
        d(fmt("| %s | %s | %d frames (%.3f s) from t = 0 | %d to %d | %d x %d | %.3f | %u at the end, %.0f on "
              "average over the image frames | frame %d |\n",
              F.name.c_str(), F.about.c_str(), F.frames, F.frames * frame_dt, F.image_from, F.frames, F.width,
              F.width, R.height, R.ref_particles, R.mean_particles, F.snapshot_frame));
    }
    d("\n");
    d("Dynamics in a random vortex field are chaotic: two nearby particles separate, so the difference "
      "between two runs grows along a trajectory whatever the step. The figures stay meaningful because "
      "that growth has a bounded horizon. The vortex field does not depend on the particles: it is a closed "
      "form of time and of the identity-keyed draws, the same in every run. A particle is born at its exact "
      "time and place in every run and dies at its exact age, so its error starts at zero at its birth and "
      "accumulates over one lifetime only (10/24 s on average; the presets' jitter spreads it by +-25% and "
      "+-30%). The only coupling between particles is the weak interaction force, through which an error "
      "can pass to a contemporary; nothing carries it further. So the error is statistically steady over "
      "the horizon instead of growing with the run's length, and the mean over 240 frames is a mean over "
      "some 24 generations of particles, not a figure that would grow with a longer run. The check: the "
      "preset's position RMS / H over the first and the second half of the horizon (columns pos_first_half "
      "and pos_second_half of docs/accuracy.csv for every setting)");
    for (const FlameResult &R : res) {
        const Row *pre = find_row(R, "integrator", [](const Row &r) { return r.preset; });
        if (pre && R.spec.name != "large")
            d(fmt("; %s %.2e and %.2e", R.spec.name.c_str(), pre->pos.rms_half(0) / R.height,
                  pre->pos.rms_half(1) / R.height));
    }
    d(". (The large flame's horizon is one lifetime from t = 0, so there its error still grows with its "
      "particles' ages, as it must.)\n\n");
    d("What the figures measure is the discretisation: each is the difference between a setting and a "
      "converged run on the same draws, over each particle's own life. The chaotic stretching within one "
      "lifetime is part of it (a local error made early in a life is amplified by the flow until death), "
      "which is what a viewer sees; the chaos beyond one lifetime is not, because no particle lives longer. "
      "The reference's own error is checked against RK4 at half its substep (candle and bonfire).\n\n");
    double eval_s = NAN;
    for (const FlameResult &R : res)
        if (R.spec.name == "large")
            for (const Row &r : R.rows)
                if (r.preset) eval_s = r.sim_cost * frame_dt;
    d(fmt("The large flame's horizon is short because its reference is expensive: the exact interaction of "
      "10,000 particles is 10^8 pairs per evaluation (%.2f s per Euler frame here, which is one evaluation), "
      "and RK4 at 1/384 s evaluates it 64 times a frame. 12 frames from t = 0 (the particle count ramps up "
      "over the first 10, so the whole reference run costs about 5.3 full frames) fit the budget of "
      "`make bench-accuracy`. Its ", eval_s));
    d(""
      "particles live exactly 10 frames (no jitter), so every particle born in the first two frames lives its "
      "whole life inside the horizon, and frames 10 to 12, the only frames in which all 10,000 are alive, are "
      "the ones whose images are compared. Its integrator settings are fewer (Euler 1/24 to 1/96, RK2 1/24 "
      "and 1/48, RK4 1/24) and each is timed over one frame, 5 repetitions, because one frame of RK4 at "
      "1/192 s would be 32 exact evaluations; the reference itself is not timed (64 evaluations a frame).\n\n");

    for (const FlameResult &R : res) {
        const FlameSpec &F = R.spec;
        d(fmt("## %s\n\n", F.name.c_str()));
        d(fmt("H = %.3f; %d image frames of %d x %d; timings: median of %d repetitions, %s.\n\n", R.height,
              F.frames - F.image_from + 1, F.width, F.width, F.reps,
              F.timing_interval >= 1.0 ? "one simulated second (24 frames) each" : "one frame of 1/24 s each"));
        d("Simulation knobs (cost in ms per simulated second; position error over H; image error in 1/255; "
          "Pareto: on the front of total time against image error, and of simulation time against position "
          "error):\n\n");
        d("| setting | ms per sim. s | total ms per frame | position RMS / H | alone | image MAE | PSNR dB | "
          "MAE alone | Pareto |\n|---|---|---|---|---|---|---|---|---|\n");
        for (const Row &r : R.rows)
            if (r.knob == "integrator") d(md_row_sim(R, r));
        for (const Row &r : R.rows)
            if (r.knob == "theta") d(md_row_sim(R, r));
        d("\nRender knobs (cost in ms per frame of " + fmt("%d x %d", F.width, F.width) + "):\n\n");
        d("| setting | render ms per frame | total ms per frame | position RMS / H | image MAE | PSNR dB | "
          "MAE alone | Pareto |\n|---|---|---|---|---|---|---|---|\n");
        for (const Row &r : R.rows)
            if (r.knob == "triangles") d(md_row_render(R, r));
        for (const Row &r : R.rows)
            if (r.knob == "samples") d(md_row_render(R, r));
        d("\n");
        if (!std::isnan(R.reference.sim_cost))
            d(fmt("The reference costs %.1f ms per simulated second and %.1f ms per frame to render (total "
                  "%.1f ms per frame). ",
                  R.reference.sim_cost * 1e3, R.reference.render_cost * 1e3, R.reference.total_ms()));
        if (F.refcheck)
            d(fmt("Its own error, against RK4 at half its substep: position RMS / H = %.1e, image MAE %.3f "
                  "at the preset's render settings (position errors within about twice that are at the "
                  "reference's own level). ",
                  R.refcheck.pos.rms() / R.height, R.refcheck.img_alone.mae()));
        d(fmt("Observed orders of the position error, log2(e(h) / e(h/2)) along the substeps: Euler %s; RK2 %s; "
              "RK4 %s. ",
              orders(R, 0).c_str(), orders(R, 1).c_str(), orders(R, 2).c_str()));
        d("\n\n");
    }

    d("## Why RK2 and RK4 fall to order 1 here\n\n");
    d(fmt("In the smooth case of `tests/test_accuracy.cpp` the integrators show their orders 1, 2 and 4. In "
          "the flames above they do not: the observed orders of RK4 are about 1. To find out why, the candle "
          "is run with one suspect removed at a time (RMS position error / H over particle-frames against RK4 "
          "at 1/384 s, %d frames from t = 0; the last row starts all runs from the reference's state, "
          "%.0f s of study in all; the observed orders in brackets):\n\n",
          O.frames, O.wall_s));
    d("| variant | integrator | 1/24 | 1/48 | 1/96 | 1/192 |\n|---|---|---|---|---|---|\n");
    const double Hc = res.empty() ? 1.0 : res[0].height;
    for (const OrderStudy::Variant &v : O.variants)
        for (int i = 0; i < 3; ++i) {
            std::string cells;
            for (int k = 0; k < 4; ++k) {
                cells += fmt(" %.2e", v.err[i][k] / Hc);
                if (k > 0 && v.err[i][k] > 0)
                    cells += fmt(" (%.2f)", std::log2(v.err[i][k - 1] / v.err[i][k]));
                cells += " |";
            }
            d(fmt("| %s | %s |%s\n", i == 0 ? v.name.c_str() : "", integrator_name(i), cells.c_str()));
        }
    d("\nWithout vortex rebirths the errors hardly change. Without the interaction they fall, and without "
      "both RK4 converges at about its order; with the interaction on but no particle born or dying inside "
      "the window it does too. So what holds every "
      "integrator to order 1 in an emitting flame is how the interaction meets births and deaths inside a "
      "substep: the particles born during a substep are emitted before its first evaluation and act on "
      "the others from the substep's start, and those that die during it act until its end "
      "(`Simulation::substep`: `emit(t1)` before the stages, `remove_dead(t1)` after them). That is an "
      "error of O(h) in the force, whatever the integrator. Random vortex rebirths add a smaller O(h) term "
      "(the field jumps in time when a vortex is reborn inside a substep). Counting a particle in the "
      "interaction only at stage times when it is alive, and splitting substeps at rebirths, would give the "
      "higher orders back; until then RK2 is the integrator that pays, and RK4 buys little over it.\n\n");

    // What the project did with the choice (scenes/*.toml, src/params.cpp).
    d("## Applied to the presets\n\nThe presets now take the study's integrator and theta: RK2 at the paper's 1/24 s is the library's\ndefault (`sim.integrator` = 1, so every preset uses it) and the exact interaction for the candle and\nthe bonfire (with the float kernel of docs/performance.md the exact sum is about 40 times cheaper\nthan when this study first ran, and the bonfire's Barnes-Hut at theta = 1.2 no longer pays). They keep the paper's K = 10 triangles a particle (the paper's table: 800 and 2,000\npolygons, which `tests/test_presets.c` asserts) instead of the study's cheapest K = 8: in every K\nsweep above K = 10 has the lower image error (total and render-only), so RK2 with K = 10 is\nexpected under the 1/255 budget too, at a slightly higher render cost; that exact combination was\nnot among the runs of the search, so it is an inference from the sweeps, not a measurement. The large flame is no preset; the study's choice for it (RK2, theta\n1.2, K = 16) is what a scene of that size should set.\n\n");
    d("## Chosen defaults: the cheapest settings below 1/255\n\n");
    d("The defaults are the cheapest combination of the knobs whose image MAE over the whole horizon, "
      "against the reference, is below 1/255. Simulation options: the integrator x substep settings on "
      "their own front (simulation time against position error) times the theta settings on theirs, each "
      "at a cost estimated from the one-knob timings (the integrator's time scaled by theta's over the "
      "preset's). Render options: every K times every sample count (K's render time scaled by the "
      "samples' over the preset's). For each render option, in order of estimated render time, the most "
      "accurate simulation option (the integrator with the least position error, exact interaction) is run "
      "first: if even it fails, no simulation can rescue that render option (assuming that a more accurate "
      "simulation does not make the image worse) and it is dropped; otherwise the simulation options are "
      "run in order of estimated cost until one passes. The search stops when a render option alone costs "
      "more than the best pass found. Every run of the search is listed below; the chosen one is then "
      "timed like the others.\n\n");
    for (const FlameResult &R : res) {
        d(fmt("### %s\n\n", R.spec.name.c_str()));
        d("| # | integrator | substep | theta | K | samples | estimated ms per frame | image MAE | PSNR dB | "
          "position RMS / H | passes |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
        for (size_t i = 0; i < R.combos.size(); ++i) {
            const Combo &c = R.combos[i];
            d(fmt("| %zu | %s | %s | %s | %d | %d | %.3f | %.3f | %.1f | %.2e | %s |\n", i + 1,
                  integrator_name(c.sim.integrator), substep_label(c.sim.substep).c_str(),
                  theta_label(c.sim.theta).c_str(), c.rs.K, c.rs.samples, c.est_ms, c.img.mae(), c.img.psnr(),
                  c.pos.rms() / R.height, c.pass() ? "yes" : "no"));
        }
        d("\n");
        if (R.chosen < 0) {
            d("No combination was evaluated.\n\n");
            continue;
        }
        const Combo &c = R.combos[static_cast<size_t>(R.chosen)];
        const Row &cr = R.chosen_row;
        const Row *pre = find_row(R, "integrator", [](const Row &r) { return r.preset; });
        d(fmt("**Chosen for %s: `sim.integrator` = %d (%s), `sim.max_substep` = %s, `interaction.theta` = %g, "
              "`render.triangles` = %d, `render.samples` = %d**%s. Measured: %.3f ms per simulated second, "
              "%.2f ms per frame to render, %.2f ms per frame in all (simulating 1/24 s + rendering); image MAE "
              "%.3f / 255 (worst frame %.3f), "
              "PSNR %.1f dB, position RMS / H %.2e.",
              R.spec.name.c_str(), c.sim.integrator, integrator_name(c.sim.integrator),
              substep_label(c.sim.substep).c_str(), c.sim.theta, c.rs.K, c.rs.samples,
              c.pass() ? "" : " (no combination tried passed: the most accurate one tried)", cr.sim_cost * 1e3,
              cr.render_cost * 1e3, cr.total_ms(), c.img.mae(), c.img.worst, c.img.psnr(),
              c.pos.rms() / R.height));
        if (pre)
            d(fmt(" Timed again side by side with it, the preset's current settings cost %.2f ms per frame "
                  "(%.2f ms in the tables above), for an image MAE of %.3f / 255. %s\n\n",
                  R.preset_retimed.total_ms(), pre->total_ms(), pre->img.mae(),
                  cr.preset ? "The choice equals the current preset values."
                            : "The choice differs from the current preset values."));
    }
    if (FILE *o = std::fopen(path.c_str(), "w")) {
        std::fputs(d.s.c_str(), o);
        std::fclose(o);
    } else {
        std::fprintf(stderr, "bench_accuracy: cannot write %s\n", path.c_str());
        std::exit(1);
    }
}

}  // namespace

int main(int argc, char **argv) {
    std::string csv = "accuracy.csv", md = "accuracy.md";
    int reps = 7, jobs = static_cast<int>(std::min(2u, std::max(1u, std::thread::hardware_concurrency())));
    bool quick = false;
    std::string command = argv[0];
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        command += " " + a;
        auto value = [&]() -> std::string {
            if (i + 1 >= argc) {
                std::fprintf(stderr, "bench_accuracy: %s needs a value\n", a.c_str());
                std::exit(2);
            }
            command += std::string(" ") + argv[i + 1];
            return argv[++i];
        };
        if (a == "--csv") csv = value();
        else if (a == "--md") md = value();
        else if (a == "--reps") reps = std::max(5, std::atoi(value().c_str()));
        else if (a == "--jobs") jobs = std::max(1, std::atoi(value().c_str()));
        else if (a == "--quick") quick = true;
        else {
            std::fprintf(stderr,
                         "usage: bench_accuracy [--csv FILE] [--md FILE] [--reps N>=5] [--jobs N] [--quick]\n");
            return 2;
        }
    }
    const double t0 = now_s();
    std::vector<FlameResult> res;
    for (const FlameSpec &f : flames(quick, reps)) {
        FlameResult r;
        r.spec = f;
        res.push_back(std::move(r));
    }
    // The largest first, so that the other thread takes the small flames.
    std::vector<size_t> order = {2, 0, 1};
    OrderStudy orders_study;
    std::fprintf(stderr, "bench_accuracy: errors (%d threads)\n", jobs);
    parallel(res.size() + 1, jobs, [&](size_t i) {
        if (i == res.size()) {
            run_order_study(orders_study);
            std::fprintf(stderr, "  order study in %.1f s\n", orders_study.wall_s);
            return;
        }
        FlameResult &R = res[order[i]];
        run_errors(R);
        std::fprintf(stderr, "  %s: errors in %.1f s\n", R.spec.name.c_str(), R.error_wall_s);
    });
    std::fprintf(stderr, "bench_accuracy: timings (one thread)\n");
    const CpuSample c0 = cpu_sample();
    for (FlameResult &R : res) run_timings(R, R.spec.name != "large");
    const CpuSample c1 = cpu_sample();
    const double others = others_cores(c0, c1), stolen = (c1.steal - c0.steal) / (c1.wall - c0.wall);
    for (FlameResult &R : res) mark_fronts(R);
    std::fprintf(stderr, "bench_accuracy: search (%d threads)\n", jobs);
    parallel(res.size(), jobs, [&](size_t i) { run_search(res[order[i]]); });
    for (FlameResult &R : res) time_chosen(R);
    const double wall = now_s() - t0;
    write_csv(csv, res);
    write_md(md, res, orders_study, command, wall, others, stolen, quick, jobs);
    for (const FlameResult &R : res)
        if (R.chosen >= 0) {
            const Row &c = R.chosen_row;
            std::printf("%s: chosen %s: %.2f ms per frame, image MAE %.3f / 255%s\n", R.spec.name.c_str(),
                        c.label.c_str(), c.total_ms(), c.img.mae(), c.preset ? " (= the preset)" : "");
        }
    std::printf("bench_accuracy: %.0f s; wrote %s and %s\n", wall, csv.c_str(), md.c_str());
    return 0;
}
