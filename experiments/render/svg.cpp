#include "experiments/render/svg.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

namespace sanrl::experiments::svg {
namespace {

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  return buf;
}

std::string tick_label(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", std::abs(v) < 1e-12 ? 0.0 : v);
  return buf;
}

std::string escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '&': out += "&amp;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

// Round numbers for axis ticks: 1, 2 or 5 times a power of ten.
double nice_step(double span, int ticks) {
  const double raw = span / std::max(1, ticks);
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (raw <= m * magnitude) return m * magnitude;
  return 10 * magnitude;
}

// Width of a text in px, from its characters (UTF-8 code points): wider than a sans-serif
// font's average glyph, so a figure sized by it clips none of its text.
double text_width(const std::string& s, double font_size) {
  std::size_t n = 0;
  for (const char c : s) n += (static_cast<unsigned char>(c) & 0xC0U) != 0x80U;
  return static_cast<double>(n) * font_size * 0.62;
}

// The chart's plot is 500 x 365 px; the legend column on its right and the figure grow to
// fit the longest label and the title.
constexpr double k_width = 760, k_height = 460;
constexpr double k_left = 70, k_right = 190, k_top = 40, k_bottom = 55;
constexpr double k_legend_text = 44, k_legend_row = 20, k_margin = 10;

}  // namespace

std::string line_chart(const Chart& c) {
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  auto extend_y = [&](double v) {
    if (std::isfinite(v)) {
      y0 = std::min(y0, v);
      y1 = std::max(y1, v);
    }
  };
  for (const auto& s : c.series) {
    for (double v : s.x) {
      x0 = std::min(x0, v);
      x1 = std::max(x1, v);
    }
    for (double v : s.y) extend_y(v);
    for (double v : s.low) extend_y(v);
    for (double v : s.high) extend_y(v);
  }
  for (const auto& l : c.levels) extend_y(l.y);
  if (!std::isfinite(x0)) x0 = 0, x1 = 1;
  if (!std::isfinite(y0)) y0 = 0, y1 = 1;
  if (x1 == x0) x1 = x0 + 1;
  if (y1 == y0) y0 -= 0.05, y1 += 0.05;
  const double pad = 0.06 * (y1 - y0);
  y0 -= pad;
  y1 += pad;

  double legend_width = 0;
  for (const auto& l : c.levels) legend_width = std::max(legend_width, text_width(l.label, 12));
  for (const auto& s : c.series) legend_width = std::max(legend_width, text_width(s.label, 12));
  const double right = std::max(k_right, std::ceil(k_legend_text + legend_width + k_margin));
  const double width = std::max({k_width - k_right + right, std::ceil(k_left + text_width(c.title, 15) + k_margin)});
  const auto entries = static_cast<double>(c.levels.size() + c.series.size());
  const double height = std::max(k_height, std::ceil(k_top + k_margin + k_legend_row * entries + k_margin));
  const double pw = width - k_left - right, ph = k_height - k_top - k_bottom;
  auto px = [&](double x) { return k_left + (x - x0) / (x1 - x0) * pw; };
  auto py = [&](double y) { return k_top + (y1 - y) / (y1 - y0) * ph; };

  std::ostringstream o;
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height
    << "\" viewBox=\"0 0 " << width << " " << height << "\" font-family=\"sans-serif\" font-size=\"12\">\n"
    << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    << "<text x=\"" << k_left << "\" y=\"24\" font-size=\"15\" font-weight=\"bold\">" << escape(c.title) << "</text>\n";
  // Grid and ticks.
  const double xs = nice_step(x1 - x0, 8), ys = nice_step(y1 - y0, 6);
  for (double x = std::ceil(x0 / xs) * xs; x <= x1 + 1e-9; x += xs) {
    o << "<line x1=\"" << num(px(x)) << "\" y1=\"" << k_top << "\" x2=\"" << num(px(x)) << "\" y2=\""
      << k_top + ph << "\" stroke=\"#e5e5e5\"/>\n<text x=\"" << num(px(x)) << "\" y=\"" << k_top + ph + 16
      << "\" text-anchor=\"middle\">" << tick_label(x) << "</text>\n";
  }
  for (double y = std::ceil(y0 / ys) * ys; y <= y1 + 1e-9; y += ys) {
    o << "<line x1=\"" << k_left << "\" y1=\"" << num(py(y)) << "\" x2=\"" << k_left + pw << "\" y2=\"" << num(py(y))
      << "\" stroke=\"#e5e5e5\"/>\n<text x=\"" << k_left - 6 << "\" y=\"" << num(py(y) + 4)
      << "\" text-anchor=\"end\">" << tick_label(y) << "</text>\n";
  }
  o << "<rect x=\"" << k_left << "\" y=\"" << k_top << "\" width=\"" << pw << "\" height=\"" << ph
    << "\" fill=\"none\" stroke=\"#333\"/>\n";
  o << "<text x=\"" << k_left + pw / 2 << "\" y=\"" << k_height - 14 << "\" text-anchor=\"middle\">"
    << escape(c.x_label) << "</text>\n";
  o << "<text transform=\"translate(18," << k_top + ph / 2 << ") rotate(-90)\" text-anchor=\"middle\">"
    << escape(c.y_label) << "</text>\n";

  double legend_y = k_top + 10;
  auto legend = [&](const std::string& label, const std::string& color, bool dashed) {
    o << "<line x1=\"" << k_left + pw + 14 << "\" y1=\"" << legend_y << "\" x2=\"" << k_left + pw + 38 << "\" y2=\""
      << legend_y << "\" stroke=\"" << color << "\" stroke-width=\"2\"" << (dashed ? " stroke-dasharray=\"6 4\"" : "")
      << "/>\n<text x=\"" << k_left + pw + k_legend_text << "\" y=\"" << legend_y + 4 << "\">" << escape(label)
      << "</text>\n";
    legend_y += k_legend_row;
  };

  for (const auto& l : c.levels) {
    o << "<line x1=\"" << k_left << "\" y1=\"" << num(py(l.y)) << "\" x2=\"" << k_left + pw << "\" y2=\""
      << num(py(l.y)) << "\" stroke=\"" << l.color << "\" stroke-width=\"1.5\" stroke-dasharray=\"6 4\"/>\n";
    legend(l.label, l.color, true);
  }
  if (c.marker_x) {
    o << "<line x1=\"" << num(px(*c.marker_x)) << "\" y1=\"" << k_top << "\" x2=\"" << num(px(*c.marker_x))
      << "\" y2=\"" << k_top + ph << "\" stroke=\"#d62728\" stroke-dasharray=\"2 3\"/>\n";
    // Right of the line, or left of it where the figure ends first.
    const bool left_of = px(*c.marker_x) + 4 + text_width(c.marker_label, 12) > width;
    o << "<text x=\"" << num(px(*c.marker_x) + (left_of ? -4 : 4)) << "\" y=\"" << k_top + 14 << "\""
      << (left_of ? " text-anchor=\"end\"" : "") << " fill=\"#d62728\">" << escape(c.marker_label) << "</text>\n";
  }
  for (const auto& s : c.series) {
    if (!s.low.empty() && s.low.size() == s.x.size() && s.high.size() == s.x.size()) {
      o << "<polygon fill=\"" << s.color << "\" fill-opacity=\"0.18\" stroke=\"none\" points=\"";
      for (std::size_t i = 0; i < s.x.size(); ++i) o << num(px(s.x[i])) << "," << num(py(s.high[i])) << " ";
      for (std::size_t i = s.x.size(); i-- > 0;) o << num(px(s.x[i])) << "," << num(py(s.low[i])) << " ";
      o << "\"/>\n";
    }
    o << "<polyline fill=\"none\" stroke=\"" << s.color << "\" stroke-width=\"2\""
      << (s.dashed ? " stroke-dasharray=\"6 4\"" : "") << " points=\"";
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) o << num(px(s.x[i])) << "," << num(py(s.y[i])) << " ";
    o << "\"/>\n";
    if (s.markers)
      for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i)
        o << "<circle cx=\"" << num(px(s.x[i])) << "\" cy=\"" << num(py(s.y[i])) << "\" r=\"3\" fill=\"" << s.color
          << "\"/>\n";
    legend(s.label, s.color, s.dashed);
  }
  o << "</svg>\n";
  return o.str();
}

std::string map_figure(const std::string& title, const sim::Map& map, const std::vector<Trajectory>& paths) {
  double x0 = std::min(map.start.x, map.target.x), x1 = std::max(map.start.x, map.target.x);
  double y0 = std::min(map.start.y, map.target.y), y1 = std::max(map.start.y, map.target.y);
  for (const auto& e : map.enemies) {
    const double r = std::max(e.fire_range, map.robot.sensor_range);
    x0 = std::min(x0, e.position.x - r);
    x1 = std::max(x1, e.position.x + r);
    y0 = std::min(y0, e.position.y - r);
    y1 = std::max(y1, e.position.y + r);
  }
  for (const auto& t : paths)
    for (const auto& p : t.points) {
      x0 = std::min(x0, p.x);
      x1 = std::max(x1, p.x);
      y0 = std::min(y0, p.y);
      y1 = std::max(y1, p.y);
    }
  x0 -= 1.5, x1 += 1.5, y0 -= 1.5, y1 += 1.5;
  const double plot_w = 700;
  const double scale = plot_w / (x1 - x0);  // px per metre, the same on both axes
  const double plot_h = (y1 - y0) * scale;
  const double top = 40, left = 20, legend_h = 24.0 * static_cast<double>(paths.size() + 2);
  const std::string key =
      "■ start, ● target (green), ● enemy: fire range (red), sensor range (orange, dashed); grid 5 m";
  // As wide as the map, or as its widest text.
  double text = std::max(text_width(title, 15), text_width(key, 12));
  for (const auto& t : paths) text = std::max(text, 30 + text_width(t.label + " (× = hit)", 12));
  const double width = std::max(left * 2 + plot_w, std::ceil(left * 2 + text)), height = top + plot_h + legend_h + 30;
  auto px = [&](double x) { return left + (x - x0) * scale; };
  auto py = [&](double y) { return top + (y1 - y) * scale; };  // y up, as on a map

  std::ostringstream o;
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << num(width) << "\" height=\"" << num(height)
    << "\" viewBox=\"0 0 " << num(width) << " " << num(height) << "\" font-family=\"sans-serif\" font-size=\"12\">\n"
    << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    << "<text x=\"" << left << "\" y=\"24\" font-size=\"15\" font-weight=\"bold\">" << escape(title) << "</text>\n"
    << "<rect x=\"" << left << "\" y=\"" << top << "\" width=\"" << num(plot_w) << "\" height=\"" << num(plot_h)
    << "\" fill=\"#fafafa\" stroke=\"#333\"/>\n";
  // A 1 m grid every 5 m.
  for (double x = std::ceil(x0 / 5) * 5; x <= x1; x += 5)
    o << "<line x1=\"" << num(px(x)) << "\" y1=\"" << top << "\" x2=\"" << num(px(x)) << "\" y2=\"" << num(top + plot_h)
      << "\" stroke=\"#e8e8e8\"/>\n";
  for (double y = std::ceil(y0 / 5) * 5; y <= y1; y += 5)
    o << "<line x1=\"" << left << "\" y1=\"" << num(py(y)) << "\" x2=\"" << num(left + plot_w) << "\" y2=\""
      << num(py(y)) << "\" stroke=\"#e8e8e8\"/>\n";
  for (const auto& e : map.enemies) {
    o << "<circle cx=\"" << num(px(e.position.x)) << "\" cy=\"" << num(py(e.position.y)) << "\" r=\""
      << num(map.robot.sensor_range * scale) << "\" fill=\"none\" stroke=\"#ff7f0e\" stroke-dasharray=\"4 3\"/>\n"
      << "<circle cx=\"" << num(px(e.position.x)) << "\" cy=\"" << num(py(e.position.y)) << "\" r=\""
      << num(e.fire_range * scale) << "\" fill=\"#d62728\" fill-opacity=\"0.10\" stroke=\"#d62728\"/>\n"
      << "<circle cx=\"" << num(px(e.position.x)) << "\" cy=\"" << num(py(e.position.y))
      << "\" r=\"5\" fill=\"#d62728\"/>\n";
  }
  o << "<circle cx=\"" << num(px(map.target.x)) << "\" cy=\"" << num(py(map.target.y)) << "\" r=\""
    << num(std::max(4.0, map.target_radius * scale)) << "\" fill=\"#2ca02c\"/>\n"
    << "<rect x=\"" << num(px(map.start.x) - 5) << "\" y=\"" << num(py(map.start.y) - 5)
    << "\" width=\"10\" height=\"10\" fill=\"#333\"/>\n";
  for (const auto& t : paths) {
    o << "<polyline fill=\"none\" stroke=\"" << t.color << "\" stroke-width=\"2.5\" points=\"";
    for (const auto& p : t.points) o << num(px(p.x)) << "," << num(py(p.y)) << " ";
    o << "\"/>\n";
    for (const auto& h : t.hits)
      o << "<path d=\"M" << num(px(h.x) - 5) << "," << num(py(h.y) - 5) << " l10,10 m-10,0 l10,-10\" stroke=\""
        << t.color << "\" stroke-width=\"2.5\"/>\n";
  }
  double ly = top + plot_h + 22;
  for (const auto& t : paths) {
    o << "<line x1=\"" << left << "\" y1=\"" << num(ly) << "\" x2=\"" << left + 24 << "\" y2=\"" << num(ly)
      << "\" stroke=\"" << t.color << "\" stroke-width=\"2.5\"/>\n<text x=\"" << left + 30 << "\" y=\"" << num(ly + 4)
      << "\">" << escape(t.label) << " (× = hit)</text>\n";
    ly += 22;
  }
  o << "<text x=\"" << left << "\" y=\"" << num(ly + 4) << "\">" << key << "</text>\n";
  o << "</svg>\n";
  return o.str();
}

}  // namespace sanrl::experiments::svg
