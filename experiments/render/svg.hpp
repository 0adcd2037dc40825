#pragma once
// The figures of `sanrl reproduce` as standalone SVG files a person can open in a browser.
#include <optional>
#include <string>
#include <vector>

#include "sim/map.hpp"

namespace sanrl::experiments::svg {

struct Series {
  std::string label;
  std::vector<double> x, y;
  std::vector<double> low, high;  // a shaded band (95 % CI) when non-empty
  std::string color = "#1f77b4";
  bool dashed = false;
  bool markers = false;
};

struct Level {  // a horizontal reference line
  std::string label;
  double y;
  std::string color = "#555555";
};

struct Chart {
  std::string title, x_label, y_label;
  std::vector<Series> series;
  std::vector<Level> levels;
  std::optional<double> marker_x;  // a vertical line (a flip point)
  std::string marker_label;
};

std::string line_chart(const Chart& chart);

struct Trajectory {
  std::string label;
  std::vector<sim::Vec2> points;
  std::vector<sim::Vec2> hits;  // where the robot was hit
  std::string color = "#1f77b4";
};

// The map to scale: target, start, each enemy with its sensor and fire circles, and paths.
std::string map_figure(const std::string& title, const sim::Map& map, const std::vector<Trajectory>& paths);

}  // namespace sanrl::experiments::svg
