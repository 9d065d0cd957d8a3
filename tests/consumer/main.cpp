// Prints Â_2 and Y00 through the installed library: 0.785398 0.282095.
#include <cstdio>

#include <shbake/core/error.h>
#include <shbake/core/sh.h>

int main() {
    const auto y = shbake::evalSH(2, 0, 0, 1);
    std::printf("shbake %s %.6f %.6f\n", shbake::version(), shbake::cosineLobe(2), y[0]);
    return 0;
}
