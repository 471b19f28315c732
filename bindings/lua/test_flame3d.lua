--[[
The LuaJIT binding against the built library:

    FLAME3D_LIBRARY=build/libflame3d.so luajit bindings/lua/test_flame3d.lua

(make test runs it with this build's library and package.path set to
bindings/lua). Exit status 0 when every check passes, 1 otherwise.
]]

local here = (arg and arg[0] or ""):match("^(.*)/[^/]*$") or "."
package.path = here .. "/?.lua;" .. package.path

local ffi = require("ffi")
local flame3d = require("flame3d")

local failures, checks = 0, 0
local function check(cond, what)
    checks = checks + 1
    if not cond then
        failures = failures + 1
        io.stderr:write("FAIL: ", what, "\n", debug.traceback("", 2), "\n")
    end
end

-- fn must raise a flame3d.Error with code; returns it.
local function expect_error(code, what, fn, ...)
    local ok, err = pcall(fn, ...)
    check(not ok, what .. ": raised an error")
    if ok then return {message = ""} end
    check(getmetatable(err) == flame3d.Error, what .. ": the error is a flame3d.Error, got " .. tostring(err))
    if getmetatable(err) ~= flame3d.Error then return {message = tostring(err)} end
    check(err.code == code, ("%s: code %s (%s), expected %d"):format(what, tostring(err.code), err.message, code))
    check(type(err.message) == "string" and err.message ~= "", what .. ": has a message")
    check(tostring(err) == err.message, what .. ": tostring gives the message")
    return err
end

local function contains(s, part) return s:find(part, 1, true) ~= nil end

local STEP = 1 / 24

-- The library and its version.
check(flame3d.library ~= nil, "the library was loaded")
check(flame3d.version():match("^%d+%.%d+%.%d+$") ~= nil, "version string " .. flame3d.version())
check(flame3d.version_number() >= 100, "version number")
local presets = flame3d.presets()
check(#presets >= 2 and presets[1] == "candle" and presets[2] == "bonfire", "presets")

-- The structs as the cdef declares them are the sizes the library uses.
do
    local cfg = ffi.new("flame_config")
    flame3d.C.flame_config_init(cfg)
    check(cfg.struct_size == ffi.sizeof("flame_config"),
          ("flame_config_init sets struct_size %d = ffi.sizeof %d"):format(cfg.struct_size, ffi.sizeof("flame_config")))
    check(cfg.max_particles == 16384 and cfg.seed == 1 and cfg.preset == nil, "flame_config defaults")
    check(ffi.sizeof("flame_camera") == 128 and ffi.sizeof("flame_vertex") == 24, "camera and vertex sizes")
end

-- A candle: create, step, particles, stats.
local f = flame3d.new{preset = "candle", seed = 1}
check(not f:closed(), "a new flame is open")
check(f:particle_count() == 0, "no particles at t = 0")
for _ = 1, 24 do f:step(STEP) end
local n = f:particle_count()
check(n > 0, "particles after a second: " .. n)
local s = f:stats()
check(math.abs(s.time - 1.0) < 1e-9, "stats.time = 1 s, got " .. s.time)
check(s.particles == n, "stats.particles = particle_count")
check(s.steps >= 24 and s.emitted >= n and s.vortices > 0, "stats counters")
local pos, temp, pn = f:particles()
check(pn == n, "particles() count")
local finite = true
for i = 0, 3 * pn - 1 do finite = finite and pos[i] == pos[i] and math.abs(pos[i]) < 100 end
for i = 0, pn - 1 do finite = finite and temp[i] >= 0 end
check(finite, "positions finite and temperatures >= 0")

-- Render: a lit image, the same bytes for the same seed, another for another.
local W, H = 64, 48
local img, size = f:render(W, H)
check(size == W * H * 4 and ffi.sizeof(img) == size, "render returns w * h * 4 bytes")
local lit, alpha_ok = 0, true
for i = 0, W * H - 1 do
    local r, g, b, a = img[4 * i], img[4 * i + 1], img[4 * i + 2], img[4 * i + 3]
    if r + g + b > 0 then lit = lit + 1 end
    alpha_ok = alpha_ok and a == math.max(r, g, b)
end
check(lit > 0, "the candle lights some pixels: " .. lit)
check(alpha_ok, "A = max(R, G, B)")

local g = flame3d.new{preset = "candle", seed = 1}
for _ = 1, 24 do g:step(STEP) end
check(f:state_hash() == g:state_hash(), "same seed, same state hash")
local img2 = g:render(W, H)
check(ffi.string(img, size) == ffi.string(img2, size), "same seed, same image")
local buf = ffi.new("uint8_t[?]", size)
local same = g:render(W, H, g:default_camera(W / H), buf)
check(same == buf and ffi.string(buf, size) == ffi.string(img, size), "render into a caller's buffer")
local other = flame3d.new{preset = "candle", seed = 2}
for _ = 1, 24 do other:step(STEP) end
check(other:state_hash() ~= f:state_hash(), "another seed, another state hash")

-- The float image: the 8-bit one is its clamped, rounded copy.
do
    local fimg, fn = f:render_float(W, H)
    check(fn == W * H * 4, "render_float returns w * h * 4 floats")
    local rounds = true
    for i = 0, fn - 1 do
        local v = math.min(math.max(fimg[i], 0), 1)
        rounds = rounds and math.abs(v * 255 - img[i]) <= 0.5001
    end
    check(rounds, "render_float rounds to render's bytes")
    expect_error(flame3d.ERR_INVALID_ARGUMENT, "render_float bad size", f.render_float, f, -1, 4)
end

-- The mesh: 3 vertices a triangle, render.triangles per particle.
local verts, vn = f:mesh(f:default_camera(1.0))
check(vn > 0 and vn % 3 == 0, "mesh vertex count " .. vn)
check(vn <= 3 * f:get_param("render.triangles") * n, "mesh size bounded by K per particle")
check(verts[0].color[0] >= 0, "mesh vertex colour")

-- Parameters by name and by id, bounds and refusals.
local info = flame3d.param_info("buoyancy.k")
check(info.id == flame3d.C.FLAME_PARAM_BUOYANCY_K and info.name == "buoyancy.k", "param_info")
check(info.min < info.max, "param bounds")
check(#flame3d.param_names() == tonumber(flame3d.C.flame_param_count()), "param_names")
f:set_param("buoyancy.k", 2.5)
check(f:get_param("buoyancy.k") == 2.5, "set/get by name")
check(f:get_param(flame3d.C.FLAME_PARAM_BUOYANCY_K) == 2.5, "get by id")
f:set_param(flame3d.C.FLAME_PARAM_EMIT_GRID, 4)
check(f:get_param("emit.grid") == 4, "set by id")

local before = f:state_hash()
local err = expect_error(flame3d.ERR_INVALID_ARGUMENT, "out of range", f.set_param, f, "buoyancy.k", 1e9)
check(contains(err.message, "buoyancy.k"), "the message names the parameter: " .. err.message)
check(err.message == ffi.string(flame3d.C.flame_last_error(f.handle)), "the library's own message")
check(err.name == "invalid argument", "the result's name")
check(f:get_param("buoyancy.k") == 2.5, "a refused value keeps the old one")
expect_error(flame3d.ERR_INVALID_ARGUMENT, "NaN", f.set_param, f, "emit.rate", 0 / 0)
expect_error(flame3d.ERR_INVALID_ARGUMENT, "non-integer", f.set_param, f, "emit.grid", 2.5)
err = expect_error(flame3d.ERR_NOT_FOUND, "unknown name", f.set_param, f, "no.such.param", 1)
check(contains(err.message, "no.such.param"), "the message names the unknown parameter")
expect_error(flame3d.ERR_INVALID_ARGUMENT, "bad id", f.get_param, f, 1000)
expect_error(flame3d.ERR_INVALID_ARGUMENT, "negative dt", f.step, f, -1)
expect_error(flame3d.ERR_INVALID_ARGUMENT, "bad image size", f.render, f, 0, 10)
expect_error(flame3d.ERR_INVALID_ARGUMENT, "small buffer", f.render, f, W, H, nil, ffi.new("uint8_t[16]"))
expect_error(flame3d.ERR_INVALID_ARGUMENT, "bad camera", flame3d.look_at,
             {0, 0, 1}, {0, 0, 1}, {0, 1, 0}, 45, 1, 0.1, 10)
check(f:state_hash() == before, "refused calls change nothing")

-- Creation errors.
err = expect_error(flame3d.ERR_NOT_FOUND, "unknown preset", flame3d.new, {preset = "no-such-preset"})
check(contains(err.message, "no-such-preset"), "the message names the preset")
expect_error(flame3d.ERR_INVALID_ARGUMENT, "max_particles 0", flame3d.new, {max_particles = 0})

-- A camera of one's own, and reset.
local cam = flame3d.look_at({0, 0.5, 3}, {0, 0.5, 0}, {0, 1, 0}, 40, 1, 0.1, 20)
local _, csize = f:render(32, 32, cam)
check(csize == 32 * 32 * 4, "render with a look_at camera")
f:reset()
check(f:particle_count() == 0 and f:stats().time == 0, "reset goes back to t = 0")

-- Effects (0.2): the candle's, none, and bits outside FLAME_EFFECT_ALL refused.
do
    local e = flame3d.new{preset = "candle", seed = 4}
    local all = tonumber(flame3d.C.FLAME_EFFECT_ALL)
    local mask = e:get_effects()
    check(mask ~= 0 and bit.band(mask, bit.bnot(all)) == 0, "the candle's effects " .. mask)
    check(e:stats().effects == mask, "stats.effects = get_effects")
    e:set_effects(0)
    check(e:get_effects() == 0, "set_effects(0)")
    e:set_effects(mask)
    expect_error(flame3d.ERR_INVALID_ARGUMENT, "unknown effect bit", e.set_effects, e, all + 1)
    check(e:get_effects() == mask, "a refused mask keeps the effects")
    check(e:threads() == 1, "one thread at first")
    e:set_threads(2)
    expect_error(flame3d.ERR_INVALID_ARGUMENT, "threads = 0", e.set_threads, e, 0)
    check(e:threads() == 2, "a refused thread count keeps the threads")
    check(e:thread_spin() == 360e-6, "the pool spins 360 us at first")
    e:set_thread_spin(0.01)
    expect_error(flame3d.ERR_INVALID_ARGUMENT, "seconds", e.set_thread_spin, e, 2)
    check(e:thread_spin() == 0.01, "a refused spin keeps the spin")
    for _ = 1, 12 do e:step(STEP) end
    check(e:stats().force_evaluations > 0, "stats counts the work")

    -- Transform: a translation by +1 in x moves every particle by +1 in x.
    local p0, _, m0 = e:particles()
    e:set_transform{1, 0, 0, 0,  0, 1, 0, 0,  0, 0, 1, 0,  1, 0, 0, 1}
    local p1, _, m1 = e:particles()
    local moved = m0 == m1 and m0 > 0
    for i = 0, m0 - 1 do
        moved = moved and math.abs(p1[3 * i] - (p0[3 * i] + 1)) < 1e-5 and p1[3 * i + 1] == p0[3 * i + 1]
    end
    check(moved, "set_transform translates the particles")
    expect_error(flame3d.ERR_INVALID_ARGUMENT, "a singular transform", e.set_transform, e,
                 {0, 0, 0, 0,  0, 0, 0, 0,  0, 0, 0, 0,  0, 0, 0, 1})
    e:set_transform(nil)
    local p2 = e:particles()
    check(p2[0] == p0[0], "set_transform(nil) restores the identity")
    e:close()
end

-- Scene text (0.2): the candle's own scene file makes the candle.
do
    local file = io.open(here .. "/../../scenes/candle.toml", "rb")
    if file then
        local text = file:read("*a")
        file:close()
        local a = flame3d.new{scene_text = text, seed = 9}
        local b = flame3d.new{preset = "candle", seed = 9}
        for _ = 1, 12 do a:step(STEP); b:step(STEP) end
        check(a:state_hash() == b:state_hash(), "scene_text of candle.toml = the candle preset")
    end
    local err2 = expect_error(flame3d.ERR_PARSE, "a bad scene", flame3d.new, {scene_text = "colour = 1\n"})
    check(contains(err2.message, "line 1"), "the parse error names the line: " .. err2.message)
end

-- close(): idempotent, and later calls raise instead of touching freed memory.
f:close()
f:close()
check(f:closed(), "closed")
err = expect_error(flame3d.ERR_INVALID_ARGUMENT, "step after close", f.step, f, STEP)
check(contains(err.message, "closed"), "the message says closed")
g, other = nil, nil
collectgarbage("collect")  -- the remaining handles are freed by ffi.gc

if failures > 0 then
    io.stderr:write(("test_flame3d.lua: %d of %d checks failed\n"):format(failures, checks))
    os.exit(1)
end
print(("test_flame3d.lua: all %d checks passed (%s, library %s)"):format(checks, flame3d.version(), flame3d.library))
