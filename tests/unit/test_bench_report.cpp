// The SVG plots of drape bench: axes over any data, including values equal to rounding.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "bench/report.hpp"

namespace drape::bench {
namespace {

// How often needle occurs in svg.
int count_of(const std::string& svg, const std::string& needle) {
  int n = 0;
  for (std::size_t at = svg.find(needle); at != std::string::npos; at = svg.find(needle, at + 1)) ++n;
  return n;
}

Plot linear_plot(std::vector<double> x, std::vector<double> y) {
  Plot plot("p", "title", "x", "y");
  plot.log_x = plot.log_y = false;
  Series s("s");
  s.x = std::move(x);
  s.y = std::move(y);
  plot.series.push_back(s);
  return plot;
}

TEST(BenchReport, ValuesApartOnlyByRoundingGetAFewTicks) {
  // Distances of 1 - 1.9e-5 that differ in their last bit: the range is below any tick step
  // that could advance from them.
  const double a = 0.9999813235, b = std::nextafter(a, 2.0);
  const std::string svg = svg_of(linear_plot({1, 5, 10, 20}, {a, b, a, b}));
  const int grid_lines = count_of(svg, "stroke=\"#ddd\"");
  EXPECT_GE(grid_lines, 4);
  EXPECT_LE(grid_lines, 40);
  EXPECT_EQ(count_of(svg, "<circle"), 4);
}

TEST(BenchReport, EqualAndZeroValuesGetAFewTicks) {
  for (const double v : {0.0, 3.0, -2.5e-9}) {
    const std::string svg = svg_of(linear_plot({1, 2}, {v, v}));
    const int grid_lines = count_of(svg, "stroke=\"#ddd\"");
    EXPECT_GE(grid_lines, 4) << v;
    EXPECT_LE(grid_lines, 40) << v;
  }
}

TEST(BenchReport, LogAxesLeaveOutNonPositivePoints) {
  Plot plot = linear_plot({1, 10, 100}, {-1.0, 0.0, 5.0});
  plot.log_x = plot.log_y = true;
  EXPECT_EQ(count_of(svg_of(plot), "<circle"), 1);
}

}  // namespace
}  // namespace drape::bench
