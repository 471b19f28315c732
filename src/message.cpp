#include "message.hpp"

#include <cstdarg>
#include <cstdio>

namespace flame3d {

std::string strf(const char *fmt, ...) {
    char buf[512];
    va_list ap;
    va_start(ap, fmt);
    std::vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    return buf;
}

}  // namespace flame3d
