// Log-log plots of error against time as SVG (shbake report --svg): the
// plotter alone; report.h builds the plots from its tables.
#pragma once
#include <optional>
#include <string>
#include <vector>

namespace shbake {

// A log-log plot of error against time: one polyline per series, each
// point labelled, decade ticks with labels on both axes, and the tolerance
// as a dashed horizontal line. Points with a time or error ≤ 0 cannot be
// drawn on log axes and are left out (the caption counts them).
struct PlotPoint {
    double seconds = 0, error = 0;  // error as a fraction
    std::string label;              // drawn beside the point ("2" for lmax 2)
};
struct PlotSeries {
    std::string name;
    std::vector<PlotPoint> points;
};
struct Plot {
    std::string title;
    std::string xLabel = "time (s)";
    std::string yLabel = "mean relative error";
    std::vector<PlotSeries> series;
    std::optional<double> tolerance;
};
// Several plots stacked in one SVG, one panel each.
std::string svgPlots(const std::vector<Plot>& plots);

}  // namespace shbake
