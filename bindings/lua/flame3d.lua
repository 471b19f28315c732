--[[
flame3d for LuaJIT: the C API through LuaJIT's ffi, straight from the header.

    local flame3d = require("flame3d")
    local f = flame3d.new{preset = "candle", seed = 1}
    f:set_param("buoyancy.k", 2.5)            -- error (a flame3d.Error) if refused
    for i = 1, 48 do f:step(1 / 24) end
    local rgba = f:render(256, 256)           -- uint8_t[256 * 256 * 4], top row first
    f:close()                                 -- or leave it to the garbage collector

The library is found through the environment variable FLAME3D_LIBRARY (a path
to libflame3d.so), then the system's libflame3d.so / libflame3d.so.0.

CDEF below is include/flame3d.h less comments, macros and FLAME_API, in the
header's order, as `luajit bindings/lua/test_cdef.lua include/flame3d.h --print`
writes it; test_cdef.lua (run by make test) fails when the two differ, so a
call added to the header must be added here too.

Errors: a failed call raises a table with metatable flame3d.Error: fields
code (the flame_result), name (flame_result_string) and message (the
library's flame_last_error text); tostring() gives the message.
]]

local ffi = require("ffi")

local M = {}

local CDEF = [[
uint32_t flame_version_number(void);

const char *flame_version_string(void);

typedef struct flame flame_t;

typedef enum flame_result {
    FLAME_OK = 0,
    FLAME_ERR_INVALID_ARGUMENT = 1,
    FLAME_ERR_OUT_OF_MEMORY = 2,
    FLAME_ERR_NOT_FOUND = 3,
    FLAME_ERR_PARSE = 4,
    FLAME_ERR_INTERNAL = 5,
    FLAME_RESULT_FORCE32 = 0x7fffffff
} flame_result;

const char *flame_result_string(flame_result r);

const char *flame_last_error(const flame_t *f);

typedef void *flame_alloc_fn(void *user, size_t size);
typedef void flame_free_fn(void *user, void *block);

typedef struct flame_config {
    uint32_t struct_size;
    uint32_t max_particles;
    uint64_t seed;
    const char *preset;
    const char *scene_text;
    flame_alloc_fn *mem_alloc;
    flame_free_fn *mem_free;
    void *mem_user;
} flame_config;

void flame_config_init(flame_config *cfg);

flame_result flame_create(const flame_config *cfg, flame_t **out);

void flame_destroy(flame_t *f);

flame_result flame_reset(flame_t *f);

flame_result flame_step(flame_t *f, double dt);

int32_t flame_preset_count(void);

const char *flame_preset_name(int32_t index);

typedef enum flame_param {
    FLAME_PARAM_SIM_MAX_SUBSTEP = 0,
    FLAME_PARAM_PARTICLE_LIFETIME = 1,
    FLAME_PARAM_EMIT_RATE = 2,
    FLAME_PARAM_EMIT_GRID = 3,
    FLAME_PARAM_EMIT_SIZE = 4,
    FLAME_PARAM_EMIT_JITTER = 5,
    FLAME_PARAM_BUOYANCY_K = 6,
    FLAME_PARAM_TEMPERATURE_MAX = 7,
    FLAME_PARAM_TEMPERATURE_CURVE = 8,
    FLAME_PARAM_INTERACTION_K = 9,
    FLAME_PARAM_VORTEX_COUNT = 10,
    FLAME_PARAM_VORTEX_RADIUS_MIN = 11,
    FLAME_PARAM_VORTEX_RADIUS_MAX = 12,
    FLAME_PARAM_VORTEX_CORE_RATIO = 13,
    FLAME_PARAM_VORTEX_SPEED_MIN = 14,
    FLAME_PARAM_VORTEX_SPEED_MAX = 15,
    FLAME_PARAM_VORTEX_LIFETIME_MIN = 16,
    FLAME_PARAM_VORTEX_LIFETIME_MAX = 17,
    FLAME_PARAM_COLOR_R = 18,
    FLAME_PARAM_COLOR_G = 19,
    FLAME_PARAM_COLOR_B = 20,
    FLAME_PARAM_COLOR_THRESHOLD = 21,
    FLAME_PARAM_RENDER_RADIUS = 22,
    FLAME_PARAM_RENDER_TRIANGLES = 23,
    FLAME_PARAM_PARTICLE_LIFETIME_JITTER = 24,
    FLAME_PARAM_WIND_X = 25,
    FLAME_PARAM_WIND_Y = 26,
    FLAME_PARAM_WIND_Z = 27,
    FLAME_PARAM_VORTEX_DRIFT = 28,
    FLAME_PARAM_FIXED_SPEED_SCALE = 29,
    FLAME_PARAM_RENDER_ACCUMULATE = 30,
    FLAME_PARAM_SIM_INTEGRATOR = 31,
    FLAME_PARAM_INTERACTION_THETA = 32,
    FLAME_PARAM_RENDER_SAMPLES = 33,
    FLAME_PARAM_FORCE32 = 0x7fffffff
} flame_param;

int32_t flame_param_count(void);

flame_result flame_param_find(const char *name, int32_t *param);

flame_result flame_param_info(int32_t param, const char **name, double *min_value,
                                        double *max_value, double *default_value);

flame_result flame_set_param(flame_t *f, int32_t param, double value);

flame_result flame_get_param(const flame_t *f, int32_t param, double *value);

typedef struct flame_camera {
    float view[16];
    float proj[16];
} flame_camera;

flame_result flame_camera_look_at(flame_camera *cam, const float eye[3],
                                            const float target[3], const float up[3],
                                            float fov_y_degrees, float aspect, float z_near,
                                            float z_far);

flame_result flame_default_camera(const flame_t *f, float aspect, flame_camera *cam);

flame_result flame_render_rgba(flame_t *f, const flame_camera *cam, uint8_t *rgba,
                                         int32_t width, int32_t height, int32_t stride_bytes);

flame_result flame_render_float(flame_t *f, const flame_camera *cam, float *rgba,
                                          int32_t width, int32_t height, int32_t stride_bytes);

typedef struct flame_vertex {
    float position[3];
    float color[3];
} flame_vertex;

flame_result flame_build_mesh(flame_t *f, const flame_camera *cam,
                                        flame_vertex *vertices, uint32_t capacity,
                                        uint32_t *count);

uint32_t flame_particle_count(const flame_t *f);

flame_result flame_get_particles(const flame_t *f, float *positions_xyz,
                                           float *temperatures, uint32_t capacity,
                                           uint32_t *count);

typedef struct flame_stats {
    uint32_t struct_size;
    uint32_t particles;
    uint32_t vortices;
    uint32_t reserved0;
    uint64_t steps;
    uint64_t emitted;
    uint64_t dropped;
    double time;
    uint32_t effects;
    uint32_t reserved1;
    uint64_t force_evaluations;
    uint64_t vortex_evaluations;
    uint64_t pair_interactions;
    uint64_t buoyancy_evaluations;
    uint64_t wind_evaluations;
    uint64_t drift_evaluations;
    uint64_t triangles_drawn;
    uint64_t pixels_shaded;
    uint64_t tree_nodes_visited;
} flame_stats;

flame_result flame_get_stats(const flame_t *f, flame_stats *stats);

typedef enum flame_effect {
    FLAME_EFFECT_RANDOM_VORTICES = 1 << 0,
    FLAME_EFFECT_FIXED_VORTICES = 1 << 1,
    FLAME_EFFECT_INTERACTION = 1 << 2,
    FLAME_EFFECT_BUOYANCY = 1 << 3,
    FLAME_EFFECT_WIND = 1 << 4,
    FLAME_EFFECT_VORTEX_DRIFT = 1 << 5,
    FLAME_EFFECT_TEMPERATURE_FADE = 1 << 6,
    FLAME_EFFECT_ALL = 0x7f,
    FLAME_EFFECT_FORCE32 = 0x7fffffff
} flame_effect;

flame_result flame_set_effects(flame_t *f, uint32_t mask);

flame_result flame_get_effects(const flame_t *f, uint32_t *mask);

flame_result flame_set_transform(flame_t *f, const float m[16]);

flame_result flame_state_hash(const flame_t *f, uint64_t *hash);

typedef void flame_task_fn(uint32_t begin, uint32_t end, uint32_t worker, void *task_context);

typedef void *flame_enqueue_task_fn(flame_task_fn *task, uint32_t item_count, uint32_t min_range,
                                    void *task_context, void *user_context);

typedef void flame_finish_task_fn(void *user_task, void *user_context);

flame_result flame_set_threads(flame_t *f, uint32_t threads);

flame_result flame_set_task_callbacks(flame_t *f, uint32_t worker_count,
                                                flame_enqueue_task_fn *enqueue,
                                                flame_finish_task_fn *finish, void *user_context);

flame_result flame_get_threads(const flame_t *f, uint32_t *workers);

flame_result flame_set_thread_spin(flame_t *f, double seconds);

flame_result flame_get_thread_spin(const flame_t *f, double *seconds);
]]

-- The binding's own version: the header it was written from.
M.HEADER_VERSION = {0, 4, 0}
M.cdef = CDEF

ffi.cdef(CDEF)

-- ---- loading the library ---------------------------------------------------

local function load_library()
    local tried = {}
    local candidates = {}
    local env = os.getenv("FLAME3D_LIBRARY")
    if env and env ~= "" then candidates[#candidates + 1] = env end
    candidates[#candidates + 1] = "flame3d"          -- libflame3d.so on the search path
    candidates[#candidates + 1] = "libflame3d.so.0"  -- the runtime package's name
    for _, name in ipairs(candidates) do
        local ok, lib = pcall(ffi.load, name)
        if ok then return lib, name end
        tried[#tried + 1] = "  " .. name .. ": " .. tostring(lib)
    end
    error("flame3d: could not load libflame3d. Tried:\n" .. table.concat(tried, "\n") ..
          "\nBuild the library or set FLAME3D_LIBRARY to the path of libflame3d.so.", 0)
end

local C, library_name = load_library()
M.C = C                    -- the raw functions, for calls this module does not wrap
M.library = library_name

do
    local runtime = tonumber(C.flame_version_number())
    local want = M.HEADER_VERSION[1] * 10000 + M.HEADER_VERSION[2] * 100 + M.HEADER_VERSION[3]
    if math.floor(runtime / 10000) ~= M.HEADER_VERSION[1] or runtime < want then
        error(("flame3d: %s is version %s, but this binding needs %d.x at least %d.%d.%d")
              :format(library_name, ffi.string(C.flame_version_string()),
                      M.HEADER_VERSION[1], unpack(M.HEADER_VERSION)), 0)
    end
end

-- ---- errors -----------------------------------------------------------------

local Error = {}
Error.__index = Error
Error.__tostring = function(e) return e.message end
M.Error = Error

-- Result codes by name, as the header numbers them.
M.OK = 0
M.ERR_INVALID_ARGUMENT = 1
M.ERR_OUT_OF_MEMORY = 2
M.ERR_NOT_FOUND = 3
M.ERR_PARSE = 4
M.ERR_INTERNAL = 5

local function raise(code, message, level)
    local name = ffi.string(C.flame_result_string(code))
    if message == nil or message == "" then message = name end
    error(setmetatable({code = code, name = name, message = message}, Error), (level or 1) + 1)
end
M.raise = raise

-- The message must be read at once: it lasts until the next call on the handle.
local function check(rc, handle)
    rc = tonumber(rc)
    if rc ~= 0 then raise(rc, ffi.string(C.flame_last_error(handle)), 2) end
end

-- ---- module functions -------------------------------------------------------

function M.version() return ffi.string(C.flame_version_string()) end
function M.version_number() return tonumber(C.flame_version_number()) end

function M.presets()
    local names = {}
    for i = 0, C.flame_preset_count() - 1 do names[#names + 1] = ffi.string(C.flame_preset_name(i)) end
    return names
end

--- The id of a parameter given by name or id; error NOT_FOUND / INVALID_ARGUMENT.
function M.param_id(p)
    if type(p) == "number" then
        if p ~= math.floor(p) then raise(M.ERR_INVALID_ARGUMENT, "flame3d: parameter id " .. p .. " is not an integer", 2) end
        return p
    end
    if type(p) ~= "string" then
        raise(M.ERR_INVALID_ARGUMENT, "flame3d: a parameter is a name or an id, not a " .. type(p), 2)
    end
    local id = ffi.new("int32_t[1]")
    check(C.flame_param_find(p, id), nil)
    return id[0]
end

--- {id, name, min, max, default} of a parameter given by name or id.
function M.param_info(p)
    local id = M.param_id(p)
    local name = ffi.new("const char *[1]")
    local v = ffi.new("double[3]")
    check(C.flame_param_info(id, name, v, v + 1, v + 2), nil)
    return {id = id, name = ffi.string(name[0]), min = v[0], max = v[1], default = v[2]}
end

function M.param_names()
    local names = {}
    for i = 0, C.flame_param_count() - 1 do names[#names + 1] = M.param_info(i).name end
    return names
end

local function vec3(t, what)
    if type(t) ~= "table" or #t ~= 3 then
        raise(M.ERR_INVALID_ARGUMENT, "flame3d: " .. what .. " must be a table of 3 numbers", 3)
    end
    return ffi.new("float[3]", t[1], t[2], t[3])
end

--- A flame_camera as gluLookAt(eye, target, up) and gluPerspective(...).
function M.look_at(eye, target, up, fov_y_degrees, aspect, z_near, z_far)
    local cam = ffi.new("flame_camera")
    check(C.flame_camera_look_at(cam, vec3(eye, "eye"), vec3(target, "target"), vec3(up, "up"),
                                 fov_y_degrees, aspect, z_near, z_far), nil)
    return cam
end

-- ---- Flame ------------------------------------------------------------------

local Flame = {}
Flame.__index = Flame
M.Flame = Flame

--- flame3d.new{preset = "candle", seed = 1, max_particles = 16384, scene_text = nil}
function M.new(opts)
    opts = opts or {}
    local cfg = ffi.new("flame_config")
    C.flame_config_init(cfg)
    if opts.preset ~= nil then cfg.preset = opts.preset end  -- read only during create
    if opts.seed ~= nil then cfg.seed = opts.seed end
    if opts.max_particles ~= nil then cfg.max_particles = opts.max_particles end
    if opts.scene_text ~= nil then cfg.scene_text = opts.scene_text end  -- TOML; wins over preset
    local out = ffi.new("flame_t *[1]")
    check(C.flame_create(cfg, out), nil)
    local handle = ffi.gc(out[0], C.flame_destroy)
    return setmetatable({handle = handle}, Flame)
end

function Flame:live()
    local h = rawget(self, "handle")
    if h == nil then raise(M.ERR_INVALID_ARGUMENT, "flame3d: this flame is closed", 3) end
    return h
end

--- Free the flame now (otherwise the garbage collector does). Idempotent.
function Flame:close()
    local h = rawget(self, "handle")
    if h ~= nil then
        self.handle = nil
        ffi.gc(h, nil)
        C.flame_destroy(h)
    end
end

function Flame:closed() return rawget(self, "handle") == nil end

function Flame:step(dt) local h = self:live(); check(C.flame_step(h, dt), h) end
function Flame:reset() local h = self:live(); check(C.flame_reset(h), h) end

function Flame:set_param(p, value)
    local h = self:live()
    check(C.flame_set_param(h, M.param_id(p), value), h)
end

function Flame:get_param(p)
    local h = self:live()
    local v = ffi.new("double[1]")
    check(C.flame_get_param(h, M.param_id(p), v), h)
    return v[0]
end

function Flame:default_camera(aspect)
    local h = self:live()
    local cam = ffi.new("flame_camera")
    check(C.flame_default_camera(h, aspect or 1.0, cam), h)
    return cam
end

--- Render width x height RGBA8 (top row first). cam defaults to the preset's
--- camera; out, if given, is a uint8_t buffer of at least width * height * 4.
--- Returns the buffer (uint8_t[width * height * 4]) and its size in bytes.
function Flame:render(width, height, cam, out)
    local h = self:live()
    cam = cam or self:default_camera(width / height)
    local size = width * height * 4
    if out == nil then
        if width >= 1 and height >= 1 and width <= 65536 and height <= 65536 and size <= 2 ^ 30 then
            out = ffi.new("uint8_t[?]", size)
        else
            out = ffi.new("uint8_t[4]")  -- the library refuses the size with its message
        end
    elseif ffi.sizeof(out) and ffi.sizeof(out) < size then
        raise(M.ERR_INVALID_ARGUMENT, ("flame3d: out has %d bytes; %d x %d pixels need %d")
              :format(ffi.sizeof(out), width, height, size), 2)
    end
    check(C.flame_render_rgba(h, cam, out, width, height, width * 4), h)
    return out, size
end

--- The image before its 8-bit conversion: float[width * height * 4],
--- unclamped linear R, G, B and A = max(R, G, B), top row first; and its
--- length in floats.
function Flame:render_float(width, height, cam)
    local h = self:live()
    cam = cam or self:default_camera(width / height)
    local n = width * height * 4
    local out
    if width >= 1 and height >= 1 and width <= 65536 and height <= 65536 and n <= 2 ^ 28 then
        out = ffi.new("float[?]", n)
    else
        out = ffi.new("float[4]")  -- the library refuses the size with its message
    end
    check(C.flame_render_float(h, cam, out, width, height, width * 16), h)
    return out, n
end

--- The triangles render draws for cam: flame_vertex[n] (3 per triangle), n.
function Flame:mesh(cam)
    local h = self:live()
    cam = cam or self:default_camera(1.0)
    local n = ffi.new("uint32_t[1]")
    check(C.flame_build_mesh(h, cam, nil, 0, n), h)
    local count = n[0]
    local v = ffi.new("flame_vertex[?]", math.max(count, 1))
    check(C.flame_build_mesh(h, cam, v, count, n), h)
    return v, tonumber(n[0])
end

function Flame:particle_count() return tonumber(C.flame_particle_count(self:live())) end

--- The live particles: float[3n] positions (x, y, z each), float[n] temperatures, n.
function Flame:particles()
    local h = self:live()
    local n = ffi.new("uint32_t[1]")
    check(C.flame_get_particles(h, nil, nil, 0, n), h)
    local count = n[0]
    local pos = ffi.new("float[?]", 3 * math.max(count, 1))
    local temp = ffi.new("float[?]", math.max(count, 1))
    check(C.flame_get_particles(h, pos, temp, count, n), h)
    return pos, temp, tonumber(n[0])
end

--- The counters as a table (64-bit counters as Lua numbers).
function Flame:stats()
    local h = self:live()
    local s = ffi.new("flame_stats")
    s.struct_size = ffi.sizeof("flame_stats")
    check(C.flame_get_stats(h, s), h)
    return {
        particles = tonumber(s.particles), vortices = tonumber(s.vortices),
        steps = tonumber(s.steps), emitted = tonumber(s.emitted),
        dropped = tonumber(s.dropped), time = s.time,
        effects = tonumber(s.effects),
        force_evaluations = tonumber(s.force_evaluations),
        vortex_evaluations = tonumber(s.vortex_evaluations),
        pair_interactions = tonumber(s.pair_interactions),
        buoyancy_evaluations = tonumber(s.buoyancy_evaluations),
        wind_evaluations = tonumber(s.wind_evaluations),
        drift_evaluations = tonumber(s.drift_evaluations),
        triangles_drawn = tonumber(s.triangles_drawn),
        pixels_shaded = tonumber(s.pixels_shaded),
    }
end

--- Enable exactly the effects in mask (flame3d.C.FLAME_EFFECT_* bits, or'ed
--- with bit.bor).
function Flame:set_effects(mask)
    local h = self:live()
    check(C.flame_set_effects(h, mask), h)
end

-- The built-in pool's thread count, 1 .. 64 (the results do not depend on it).
function Flame:set_threads(n)
    local h = self:live()
    check(C.flame_set_threads(h, n), h)
end

function Flame:threads()
    local h = self:live()
    local n = ffi.new("uint32_t[1]")
    check(C.flame_get_threads(h, n), h)
    return tonumber(n[0])
end

-- Seconds the pool's threads spin for the next job before they sleep, 0 .. 1.
function Flame:set_thread_spin(seconds)
    local h = self:live()
    check(C.flame_set_thread_spin(h, seconds), h)
end

function Flame:thread_spin()
    local h = self:live()
    local v = ffi.new("double[1]")
    check(C.flame_get_thread_spin(h, v), h)
    return tonumber(v[0])
end

function Flame:get_effects()
    local h = self:live()
    local m = ffi.new("uint32_t[1]")
    check(C.flame_get_effects(h, m), h)
    return tonumber(m[0])
end

--- Place the flame in the world: m is a table of 16 numbers, a column-major
--- affine matrix (flame frame -> world); nil restores the identity.
function Flame:set_transform(m)
    local h = self:live()
    local cm = nil
    if m ~= nil then
        if type(m) ~= "table" or #m ~= 16 then
            raise(M.ERR_INVALID_ARGUMENT, "flame3d: set_transform takes a table of 16 numbers or nil", 2)
        end
        cm = ffi.new("float[16]", m)
    end
    check(C.flame_set_transform(h, cm), h)
end

--- The 64-bit state hash, as a uint64_t cdata (compare with ==).
function Flame:state_hash()
    local h = self:live()
    local v = ffi.new("uint64_t[1]")
    check(C.flame_state_hash(h, v), h)
    return v[0]
end

return M
