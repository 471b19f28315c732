// printf-style formatting into a std::string, for error messages.
#pragma once
#include <string>

namespace flame3d {

#if defined(__GNUC__)
__attribute__((format(printf, 1, 2)))
#endif
std::string strf(const char *fmt, ...);

}  // namespace flame3d
