/* Runs the checks of the header compiled as C99 and as C++11. */
#include <stdio.h>

int header_c99_check(void);
int header_cxx_check(void);

int main(void) {
    const int c = header_c99_check();
    const int cxx = header_cxx_check();
    if (c != 0) fprintf(stderr, "header_c99_check failed: %d\n", c);
    if (cxx != 0) fprintf(stderr, "header_cxx_check failed: %d\n", cxx);
    return c != 0 || cxx != 0;
}
