#include "shbake/quality/svg.h"

#include <algorithm>
#include <cmath>

#include "core/format.h"

namespace shbake {

// ---------------------------------------------------------------------------
// SVG

namespace {

std::string xmlEscape(const std::string& s) {
    std::string out;
    for (char c : s) {
        switch (c) {
        case '&': out += "&amp;"; break;
        case '<': out += "&lt;"; break;
        case '>': out += "&gt;"; break;
        case '"': out += "&quot;"; break;
        default: out += c;
        }
    }
    return out;
}

// Decades [lo, hi] (powers of ten) covering the values, at least one apart.
std::pair<int, int> decades(double lo, double hi) {
    int a = int(std::floor(std::log10(lo) + 1e-9)), b = int(std::ceil(std::log10(hi) - 1e-9));
    if (b <= a) b = a + 1;
    return {a, b};
}

std::string tickLabel(int decade, double mantissa, bool asPercent) {
    const double v = mantissa * std::pow(10.0, decade) * (asPercent ? 100 : 1);
    return formatNumber("%.6g", v) + (asPercent ? "%" : "");
}

const char* kPalette[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf"};

}  // namespace

namespace {

constexpr double kPanelW = 800, kPanelH = 500;

// One plot: the elements of a kPanelW × kPanelH panel.
std::string svgPanel(const Plot& plot) {
    constexpr double W = kPanelW, H = kPanelH, left = 90, right = 210, top = 50, bottom = 70;
    const double pw = W - left - right, ph = H - top - bottom;
    double xlo = INFINITY, xhi = -INFINITY, ylo = INFINITY, yhi = -INFINITY;
    int hidden = 0;
    for (const PlotSeries& s : plot.series)
        for (const PlotPoint& p : s.points) {
            if (!(p.seconds > 0) || !(p.error > 0) || !std::isfinite(p.seconds) || !std::isfinite(p.error)) {
                ++hidden;
                continue;
            }
            xlo = std::min(xlo, p.seconds), xhi = std::max(xhi, p.seconds);
            ylo = std::min(ylo, p.error), yhi = std::max(yhi, p.error);
        }
    if (plot.tolerance && *plot.tolerance > 0) ylo = std::min(ylo, *plot.tolerance), yhi = std::max(yhi, *plot.tolerance);
    if (!(xlo <= xhi)) xlo = 1e-3, xhi = 1;
    if (!(ylo <= yhi)) ylo = 1e-3, yhi = 1;
    // A margin of 25% on each side, so no point or tolerance sits on the frame.
    // (Not structured bindings: clang 14, which builds the fuzzers, cannot
    // capture those in the lambdas below.)
    const std::pair<int, int> xd = decades(xlo / 1.25, xhi * 1.25), yd = decades(ylo / 1.25, yhi * 1.25);
    const int xa = xd.first, xb = xd.second, ya = yd.first, yb = yd.second;
    auto X = [&](double v) { return left + pw * (std::log10(v) - xa) / (xb - xa); };
    auto Y = [&](double v) { return top + ph * (1 - (std::log10(v) - ya) / (yb - ya)); };
    auto num = [](double v) { return formatNumber("%.2f", v); };

    std::string s = "<rect width=\"" + num(W) + "\" height=\"" + num(H) + "\" fill=\"white\"/>\n";
    s += "<text x=\"" + num(left + pw / 2) + "\" y=\"24\" text-anchor=\"middle\" font-size=\"15\">" + xmlEscape(plot.title) + "</text>\n";
    // Grid and ticks: a labelled line per decade, unlabelled ones at 2..9
    // (labelled at 2 and 5 when the axis spans a single decade).
    s += "<g class=\"grid\" stroke=\"#e0e0e0\" stroke-width=\"1\">\n";
    std::string labels;
    for (int axis = 0; axis < 2; ++axis) {
        const int a = axis == 0 ? xa : ya, b = axis == 0 ? xb : yb;
        for (int d = a; d <= b; ++d)
            for (int m = 1; m <= 9; ++m) {
                if (d == b && m > 1) break;
                const double v = m * std::pow(10.0, d);
                const bool labelled = m == 1 || (b - a == 1 && (m == 2 || m == 5));
                const std::string stroke = m == 1 ? " stroke=\"#b0b0b0\"" : "";
                if (axis == 0) {
                    const double x = X(v);
                    s += "<line x1=\"" + num(x) + "\" y1=\"" + num(top) + "\" x2=\"" + num(x) + "\" y2=\"" + num(top + ph) + "\"" + stroke + "/>\n";
                    if (labelled)
                        labels += "<text class=\"tick\" x=\"" + num(x) + "\" y=\"" + num(top + ph + 18) + "\" text-anchor=\"middle\">" +
                                  tickLabel(d, m, false) + "</text>\n";
                } else {
                    const double y = Y(v);
                    s += "<line x1=\"" + num(left) + "\" y1=\"" + num(y) + "\" x2=\"" + num(left + pw) + "\" y2=\"" + num(y) + "\"" + stroke + "/>\n";
                    if (labelled)
                        labels += "<text class=\"tick\" x=\"" + num(left - 8) + "\" y=\"" + num(y + 4) + "\" text-anchor=\"end\">" +
                                  tickLabel(d, m, true) + "</text>\n";
                }
            }
    }
    s += "</g>\n" + labels;
    s += "<rect x=\"" + num(left) + "\" y=\"" + num(top) + "\" width=\"" + num(pw) + "\" height=\"" + num(ph) +
         "\" fill=\"none\" stroke=\"black\"/>\n";
    s += "<text class=\"xlabel\" x=\"" + num(left + pw / 2) + "\" y=\"" + num(H - 22) + "\" text-anchor=\"middle\">" +
         xmlEscape(plot.xLabel) + " (log)</text>\n";
    s += "<text class=\"ylabel\" transform=\"translate(22 " + num(top + ph / 2) + ") rotate(-90)\" text-anchor=\"middle\">" +
         xmlEscape(plot.yLabel) + " (log)</text>\n";
    if (plot.tolerance && *plot.tolerance > 0) {
        const double y = Y(*plot.tolerance);
        s += "<line class=\"tolerance\" x1=\"" + num(left) + "\" y1=\"" + num(y) + "\" x2=\"" + num(left + pw) + "\" y2=\"" + num(y) +
             "\" stroke=\"#d62728\" stroke-width=\"1.5\" stroke-dasharray=\"6 4\"/>\n";
        s += "<text x=\"" + num(left + pw - 4) + "\" y=\"" + num(y - 5) + "\" text-anchor=\"end\" fill=\"#d62728\">tolerance " +
             xmlEscape(shortPercent(*plot.tolerance)) + "</text>\n";
    }
    for (std::size_t i = 0; i < plot.series.size(); ++i) {
        const PlotSeries& ser = plot.series[i];
        const std::string colour = kPalette[i % (sizeof kPalette / sizeof *kPalette)];
        std::string points, marks;
        for (const PlotPoint& p : ser.points) {
            if (!(p.seconds > 0) || !(p.error > 0) || !std::isfinite(p.seconds) || !std::isfinite(p.error)) continue;
            points += num(X(p.seconds)) + "," + num(Y(p.error)) + " ";
            marks += "<circle cx=\"" + num(X(p.seconds)) + "\" cy=\"" + num(Y(p.error)) + "\" r=\"3\"/>\n";
            if (!p.label.empty())
                marks += "<text x=\"" + num(X(p.seconds) + 5) + "\" y=\"" + num(Y(p.error) - 4) + "\" font-size=\"10\">" +
                         xmlEscape(p.label) + "</text>\n";
        }
        s += "<g class=\"series\" data-name=\"" + xmlEscape(ser.name) + "\" fill=\"" + colour + "\">\n";
        if (!points.empty()) {
            points.pop_back();
            s += "<polyline points=\"" + points + "\" fill=\"none\" stroke=\"" + colour + "\" stroke-width=\"1.5\"/>\n";
        }
        s += marks + "</g>\n";
        const double ly = top + 10 + 20 * double(i);
        s += "<line x1=\"" + num(left + pw + 14) + "\" y1=\"" + num(ly) + "\" x2=\"" + num(left + pw + 40) + "\" y2=\"" + num(ly) +
             "\" stroke=\"" + colour + "\" stroke-width=\"2\"/>\n";
        s += "<text class=\"legend\" x=\"" + num(left + pw + 46) + "\" y=\"" + num(ly + 4) + "\">" + xmlEscape(ser.name) + "</text>\n";
    }
    if (hidden > 0)
        s += "<text x=\"" + num(left) + "\" y=\"" + num(H - 6) + "\" font-size=\"10\">" + std::to_string(hidden) +
             " point(s) with zero time or error are not drawn on log axes</text>\n";
    return s;
}

}  // namespace

std::string svgPlots(const std::vector<Plot>& plots) {
    const double h = kPanelH * std::max<std::size_t>(1, plots.size());
    auto num = [](double v) { return formatNumber("%.2f", v); };
    std::string s = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
    s += "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + num(kPanelW) + "\" height=\"" + num(h) + "\" viewBox=\"0 0 " +
         num(kPanelW) + " " + num(h) + "\" font-family=\"sans-serif\" font-size=\"12\">\n";
    for (std::size_t i = 0; i < plots.size(); ++i)
        s += "<g class=\"panel\" transform=\"translate(0 " + num(kPanelH * double(i)) + ")\">\n" + svgPanel(plots[i]) + "</g>\n";
    return s + "</svg>\n";
}

}  // namespace shbake
