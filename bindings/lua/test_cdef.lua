--[[
The Lua binding's ffi.cdef against the C header, declaration by declaration.

    luajit test_cdef.lua path/to/include/flame3d.h path/to/bindings/lua/flame3d.lua

Both texts are reduced to their declarations: comments, preprocessor lines
(with their continuations), extern "C" { } and FLAME_API removed, whitespace
normalised; then split at each top-level ';'. With --print instead of the
module's path, it prints the header so reduced (before the whitespace is
normalised): the text of CDEF. The two lists must be equal, in
order: every FLAME_API function, every enum value and every struct field. No
library is loaded: this is a check of text.

Exit status 0 when they match, 1 with the differences listed otherwise.
]]

local header_path, module_path = arg[1], arg[2]
if not header_path or not module_path then
    io.stderr:write("usage: luajit test_cdef.lua FLAME3D_H FLAME3D_LUA\n" ..
                    "       luajit test_cdef.lua FLAME3D_H --print   (the cdef for the header)\n")
    os.exit(2)
end

local function read(path)
    local f, err = io.open(path, "rb")
    if not f then
        io.stderr:write("test_cdef: ", err, "\n")
        os.exit(2)
    end
    local s = f:read("*a")
    f:close()
    return s
end

-- C text less comments, preprocessor lines (with their continuations),
-- extern "C" { } and FLAME_API; blank lines squeezed, none inside braces.
-- With --print this is the cdef to paste into flame3d.lua.
local function strip(text)
    text = text:gsub("/%*.-%*/", "")         -- block comments
    text = text:gsub("//[^\n]*", "")         -- line comments
    local kept, depth = {}, 0
    local continuing = false
    for line in (text .. "\n"):gmatch("([^\n]*)\n") do
        local is_pp = continuing or line:match("^%s*#")
        continuing = is_pp and line:match("\\%s*$") ~= nil
        line = line:gsub("%s+$", ""):gsub("%f[%w_]FLAME_API%s+", "")
        if not is_pp and not line:match('^%s*extern%s+"C"%s*{$') and not line:match("^%s*}$") then
            local blank = line:match("^%s*$") ~= nil
            if not (blank and (depth > 0 or #kept == 0 or kept[#kept] == "")) then
                kept[#kept + 1] = blank and "" or line
            end
            local _, opens = line:gsub("{", "")
            local _, closes = line:gsub("}", "")
            depth = depth + opens - closes
        end
    end
    while kept[#kept] == "" do kept[#kept] = nil end
    return table.concat(kept, "\n") .. "\n"
end

-- Declarations of C text, normalised, split at top-level semicolons.
local function declarations(text)
    text = strip(text)
    text = text:gsub("%s+", " ")
    -- No spaces next to punctuation: "const char *name" == "const char* name".
    text = text:gsub(" ?([%(%)%[%]{},;=%*]) ?", "%1")
    local decls, depth, start = {}, 0, 1
    for i = 1, #text do
        local c = text:sub(i, i)
        if c == "{" then
            depth = depth + 1
        elseif c == "}" then
            depth = depth - 1
        elseif c == ";" and depth == 0 then
            local d = text:sub(start, i):gsub("^ +", "")
            if d ~= "" then decls[#decls + 1] = d end
            start = i + 1
        end
    end
    local rest = text:sub(start):gsub("^ +", ""):gsub(" +$", "")
    if rest ~= "" then decls[#decls + 1] = rest end
    return decls
end

-- The name a declaration declares: a function's name or a typedef's.
local function declared_name(d)
    if not d:find("{", 1, true) then
        local fn = d:match("^[^(]-([%w_]+)%(")
        if fn then return fn end
    end
    return d:match("([%w_]+);$") or d
end

if module_path == "--print" then
    io.write(strip(read(header_path)))
    os.exit(0)
end

local src = read(module_path)
local cdef = src:match("local CDEF = %[%[\n(.-)%]%]")
if not cdef then
    io.stderr:write("test_cdef: no 'local CDEF = [[ ... ]]' block in ", module_path, "\n")
    os.exit(1)
end

local want = declarations(read(header_path))
local have = declarations(cdef)

local function names(list)
    local set, order = {}, {}
    for _, d in ipairs(list) do
        local n = declared_name(d)
        set[n] = d
        order[#order + 1] = n
    end
    return set, order
end
local want_set, want_order = names(want)
local have_set, have_order = names(have)

local problems = {}
local function problem(s) problems[#problems + 1] = s end

for _, n in ipairs(want_order) do
    if not have_set[n] then
        problem("missing from the cdef: " .. n .. "\n    header: " .. want_set[n])
    elseif have_set[n] ~= want_set[n] then
        problem("differs: " .. n .. "\n    header: " .. want_set[n] .. "\n    cdef:   " .. have_set[n])
    end
end
for _, n in ipairs(have_order) do
    if not want_set[n] then problem("in the cdef but not in the header: " .. n) end
end
if #problems == 0 then
    for i = 1, math.max(#want, #have) do
        if want[i] ~= have[i] then
            problem(("declaration %d is out of the header's order:\n    header: %s\n    cdef:   %s")
                    :format(i, tostring(want[i]), tostring(have[i])))
            break
        end
    end
end

-- The FLAME_API functions, counted separately for the summary line.
local functions = 0
for line in read(header_path):gmatch("[^\n]+") do
    if line:match("^FLAME_API ") then functions = functions + 1 end
end

if #problems > 0 then
    io.stderr:write("test_cdef: ", module_path, " does not match ", header_path, ":\n")
    for _, p in ipairs(problems) do io.stderr:write("  ", p, "\n") end
    io.stderr:write("Update CDEF in bindings/lua/flame3d.lua (and the wrappers there) to the header;\n" ..
                    "the new CDEF is printed by: luajit ", arg[0], " ", header_path, " --print\n")
    os.exit(1)
end
print(("test_cdef: the cdef matches the header: %d declarations, %d FLAME_API functions")
      :format(#want, functions))
