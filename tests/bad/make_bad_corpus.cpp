// make_bad_corpus DIR SAMPLES: writes the bad-input corpus (corpus.h) into
// DIR, replacing what was there. ctest runs it once as the fixture of
// corpus_test; run it by hand to look at the files.
#include <cstdio>
#include <exception>
#include <filesystem>

#include "corpus.h"

int main(int argc, char** argv) {
    if (argc != 3) {
        std::fprintf(stderr, "usage: make_bad_corpus DIR SAMPLES\n");
        return 2;
    }
    try {
        std::filesystem::remove_all(argv[1]);
        std::filesystem::create_directories(argv[1]);
        shbake::corpus::writeCorpus(argv[1], argv[2]);
        std::printf("make_bad_corpus: %zu cases in %s\n", shbake::corpus::cases().size(), argv[1]);
        return 0;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "make_bad_corpus: %s\n", e.what());
        return 1;
    }
}
