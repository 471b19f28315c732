// A C++ program using an installed flame3d through CMake's find_package and
// the header-only wrapper flame3d.hpp (tests/install_test.sh).
#include <flame3d.hpp>

#include <cstdio>

int main() {
    try {
        flame3d::Flame f("bonfire", 3);
        f.set_param("buoyancy.k", 3.0);
        for (int i = 0; i < 24; ++i) f.step(1.0 / 24);
        const std::vector<std::uint8_t> rgba = f.render(f.default_camera(1.0f), 32, 32);
        unsigned lit = 0;
        for (std::size_t i = 3; i < rgba.size(); i += 4) lit += rgba[i] != 0;
        try {
            f.set_param("buoyancy.k", 1e9);
            std::fprintf(stderr, "cpp consumer: an out-of-range value was accepted\n");
            return 1;
        } catch (const flame3d::Error &e) {
            if (e.code() != FLAME_ERR_INVALID_ARGUMENT) return 1;
        }
        std::printf("cpp consumer: flame3d %s, %u particles, %u lit pixels\n",
                    flame3d::version_string().c_str(), f.particle_count(), lit);
        return lit > 0 ? 0 : 1;
    } catch (const flame3d::Error &e) {
        std::fprintf(stderr, "cpp consumer: %s\n", e.what());
        return 1;
    }
}
