// Replays fuzz inputs through LLVMFuzzerTestOneInput without libFuzzer, so
// that ctest (any compiler, with or without sanitizers) runs the seed corpus
// and every regression input found by the fuzzer.
//
//   replay FILE_OR_DIR...
#include <dirent.h>
#include <sys/stat.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static bool replay_file(const std::string &path) {
    FILE *f = std::fopen(path.c_str(), "rb");
    if (!f) {
        std::fprintf(stderr, "replay: cannot open %s\n", path.c_str());
        return false;
    }
    std::vector<uint8_t> bytes;
    uint8_t buf[4096];
    size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) bytes.insert(bytes.end(), buf, buf + n);
    std::fclose(f);
    LLVMFuzzerTestOneInput(bytes.data(), bytes.size());
    return true;
}

int main(int argc, char **argv) {
    int files = 0, bad = 0;
    for (int i = 1; i < argc; ++i) {
        struct stat st;
        if (stat(argv[i], &st) != 0) {
            std::fprintf(stderr, "replay: no such file or directory: %s\n", argv[i]);
            return 1;
        }
        std::vector<std::string> paths;
        if (S_ISDIR(st.st_mode)) {
            DIR *d = opendir(argv[i]);
            if (!d) return 1;
            while (const dirent *e = readdir(d))
                if (e->d_name[0] != '.') paths.push_back(std::string(argv[i]) + "/" + e->d_name);
            closedir(d);
            std::sort(paths.begin(), paths.end());
        } else {
            paths.push_back(argv[i]);
        }
        for (const std::string &p : paths) {
            bad += !replay_file(p);
            ++files;
        }
    }
    if (files == 0) {
        std::fprintf(stderr, "replay: no inputs\n");
        return 1;
    }
    std::printf("replayed %d inputs: %d passed, %d failed\n", files, files - bad, bad);
    return bad ? 1 : 0;
}
