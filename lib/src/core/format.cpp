#include "core/format.h"

#include <charconv>
#include <stdexcept>

namespace shbake {

std::string formatNumber(std::string_view format, double value) {
    std::string out;
    bool converted = false;
    for (std::size_t i = 0; i < format.size(); ++i) {
        if (format[i] != '%') {
            out += format[i];
            continue;
        }
        if (++i < format.size() && format[i] == '%') {
            out += '%';
            continue;
        }
        if (converted) throw std::invalid_argument("formatNumber: more than one conversion in " + std::string(format));
        const bool left = i < format.size() && format[i] == '-';
        if (left) ++i;
        std::size_t width = 0;
        while (i < format.size() && format[i] >= '0' && format[i] <= '9') width = 10 * width + std::size_t(format[i++] - '0');
        int precision = 6;  // printf's default for f, e and g
        if (i < format.size() && format[i] == '.') {
            precision = 0;
            while (++i < format.size() && format[i] >= '0' && format[i] <= '9') precision = 10 * precision + (format[i] - '0');
        }
        if (i >= format.size()) throw std::invalid_argument("formatNumber: no conversion in " + std::string(format));
        std::chars_format kind;
        switch (format[i]) {
        case 'f': kind = std::chars_format::fixed; break;
        case 'e': kind = std::chars_format::scientific; break;
        case 'g': kind = std::chars_format::general; break;
        default: throw std::invalid_argument("formatNumber: unsupported conversion in " + std::string(format));
        }
        // %f of 1e308 has 309 digits before the point.
        char buf[400];
        const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, value, kind, precision);
        if (ec != std::errc()) throw std::invalid_argument("formatNumber: " + std::string(format) + " does not fit");
        std::string number(buf, end);
        if (number.size() < width) number.insert(left ? number.size() : 0, width - number.size(), ' ');
        out += number;
        converted = true;
    }
    if (!converted) throw std::invalid_argument("formatNumber: no conversion in " + std::string(format));
    return out;
}

std::string shortPercent(double fraction) { return formatNumber("%.4g%%", 100 * fraction); }

std::string formatCFloat(double value) {
    std::string s = formatNumber("%.9g", value);
    if (s.find_first_of(".e") == std::string::npos) s += ".0";
    return s + "f";
}

}  // namespace shbake
