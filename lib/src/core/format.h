// Numbers as text whatever the locale (internal to the library). snprintf
// follows LC_NUMERIC: a program that links libshbake and sets a
// comma-decimal locale would get "0,5" in JSON, CSV and reports. These go
// through std::to_chars, which the standard defines as printf in the "C"
// locale, so the bytes are those snprintf gives there.
#pragma once
#include <string>
#include <string_view>

namespace shbake {

// `value` through a printf-style format holding literal text ("%%" is a
// '%') and exactly one conversion %[-][width][.precision](f|e|g), e.g.
// "%.17g", "%9.2f ms", "%.4g%%". Throws std::invalid_argument on another
// format (a programming error, never input).
std::string formatNumber(std::string_view format, double value);

// A fraction as a short percentage for prose: 0.01 -> "1%", 0.00125 ->
// "0.125%" (%.4g of 100 x fraction).
std::string shortPercent(double fraction);

// A float literal of C and C++ (%.9g, with a decimal point where %g gives
// none, then 'f'): "0.5f", "3.0f", "1e-07f" ("3f" is not C).
std::string formatCFloat(double value);

}  // namespace shbake
