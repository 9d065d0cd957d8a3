// Make and Ninja dependency files (--depfile): which files a command read,
// in the syntax both read ("TARGET: DEP DEP ...").
#pragma once
#include <string>
#include <vector>

namespace shbake {

// The OpenColorIO config in use (colour.h: $OCIO, else the bundled one) and
// every LUT its colour spaces, looks and view transforms name that resolves
// to a file: what converting any colour space may read.
std::vector<std::string> ocioConfigFiles();

// "TARGET: DEP ...\n", each path with Make's specials escaped (space, '#',
// '$', '\' before a space), duplicates dropped in order. A path with a
// newline cannot be written: Error(target, ...).
std::string depfileText(const std::string& target, const std::vector<std::string>& inputs);

}  // namespace shbake
