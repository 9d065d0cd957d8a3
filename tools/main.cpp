// shbake: SH lighting and radiance transfer baking (shbake(1)).
#include "cli.h"

int main(int argc, char** argv) { return shbake::cli::run(argc, argv); }
