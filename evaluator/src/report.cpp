#include "navsafe/evaluator/report.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include "navsafe/evaluator/json.h"
#include "navsafe/evaluator/record_replay.h"
#include "navsafe/evaluator/results_io.h"

namespace navsafe {
namespace eval {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

const char* kPlannerColors[] = {"#1f77b4", "#d62728", "#2ca02c", "#17becf", "#7f7f7f", "#bcbd22"};
const char* kClassColors[] = {"#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#006d2c", "#fdae6b"};
const char* PlannerColor(size_t i) { return kPlannerColors[i % 6]; }
// Colour by class name for the paper's three classes, else by index.
const char* ClassColor(const std::string& name, size_t index) {
  if (name == "adult") return kClassColors[0];
  if (name == "child") return kClassColors[1];
  if (name == "elder") return kClassColors[2];
  return kClassColors[3 + index % 3];
}

std::string Esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '<':
        o += "&lt;";
        break;
      case '>':
        o += "&gt;";
        break;
      case '&':
        o += "&amp;";
        break;
      case '"':
        o += "&quot;";
        break;
      default:
        o.push_back(c);
    }
  }
  return o;
}

std::string N(double v, int dec = 1) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.*f", dec, v);
  return buf;
}

std::string TickLabel(double v) {
  char buf[32];
  const double a = std::fabs(v);
  if (a >= 1e6)
    std::snprintf(buf, sizeof(buf), "%gM", v / 1e6);
  else if (a >= 1e4)
    std::snprintf(buf, sizeof(buf), "%gk", v / 1e3);
  else
    std::snprintf(buf, sizeof(buf), "%g", std::fabs(v) < 1e-12 ? 0.0 : v);
  return buf;
}

// "Nice" tick positions covering [lo, hi] with about `target` intervals.
std::vector<double> NiceTicks(double lo, double hi, int target) {
  std::vector<double> t;
  if (!std::isfinite(lo) || !std::isfinite(hi)) return {};
  if (!(hi > lo)) return {lo};
  const double raw = (hi - lo) / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (raw <= m * mag) {
      step = m * mag;
      break;
    }
  // Integer tick indices: a step below the values' resolution (1e20 and
  // 1e20 + 1e4) must not stall the loop, nor a huge range make millions.
  const double k0 = std::ceil(lo / step - 1e-9), k1 = std::floor(hi / step + 1e-9);
  if (!std::isfinite(k0) || !std::isfinite(k1) || k1 - k0 > 1000) return {lo, hi};
  const int n = static_cast<int>(k1 - k0);
  for (int i = 0; i <= n; ++i) t.push_back((k0 + i) * step);
  if (t.empty()) t = {lo, hi};
  return t;
}

// Minimal SVG writer.
class Svg {
 public:
  Svg(double w, double h, const std::string& label) {
    o_ << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << N(w, 0) << "\" height=\""
       << N(h, 0) << "\" viewBox=\"0 0 " << N(w, 0) << " " << N(h, 0)
       << "\" role=\"img\" aria-label=\"" << Esc(label) << "\" font-family=\"sans-serif\">\n";
  }
  void Raw(const std::string& s) { o_ << s; }
  void Line(double x1, double y1, double x2, double y2, const std::string& stroke, double sw,
            const std::string& dash = "") {
    o_ << "<line x1=\"" << N(x1) << "\" y1=\"" << N(y1) << "\" x2=\"" << N(x2) << "\" y2=\""
       << N(y2) << "\" stroke=\"" << stroke << "\" stroke-width=\"" << N(sw, 2) << "\"";
    if (!dash.empty()) o_ << " stroke-dasharray=\"" << dash << "\"";
    o_ << "/>\n";
  }
  void Circle(double cx, double cy, double r, const std::string& fill, const std::string& stroke,
              double sw, double opacity = 1.0, const std::string& title = "",
              const std::string& dash = "") {
    o_ << "<circle cx=\"" << N(cx) << "\" cy=\"" << N(cy) << "\" r=\"" << N(r, 2) << "\" fill=\""
       << fill << "\" stroke=\"" << stroke << "\" stroke-width=\"" << N(sw, 2) << "\"";
    if (opacity < 1.0) o_ << " opacity=\"" << N(opacity, 2) << "\"";
    if (!dash.empty()) o_ << " stroke-dasharray=\"" << dash << "\"";
    if (title.empty()) {
      o_ << "/>\n";
    } else {
      o_ << "><title>" << Esc(title) << "</title></circle>\n";
    }
  }
  void Rect(double x, double y, double w, double h, const std::string& fill,
            const std::string& stroke = "none", double opacity = 1.0,
            const std::string& title = "") {
    o_ << "<rect x=\"" << N(x) << "\" y=\"" << N(y) << "\" width=\"" << N(std::max(0.0, w))
       << "\" height=\"" << N(std::max(0.0, h)) << "\" fill=\"" << fill << "\" stroke=\"" << stroke
       << "\"";
    if (opacity < 1.0) o_ << " opacity=\"" << N(opacity, 2) << "\"";
    if (title.empty()) {
      o_ << "/>\n";
    } else {
      o_ << "><title>" << Esc(title) << "</title></rect>\n";
    }
  }
  void Text(double x, double y, const std::string& s, double size, const std::string& anchor,
            const std::string& fill = "#222", double rotate = 0.0) {
    o_ << "<text x=\"" << N(x) << "\" y=\"" << N(y) << "\" font-size=\"" << N(size, 1)
       << "\" text-anchor=\"" << anchor << "\" fill=\"" << fill << "\"";
    if (rotate != 0.0)
      o_ << " transform=\"rotate(" << N(rotate) << " " << N(x) << " " << N(y) << ")\"";
    o_ << ">" << Esc(s) << "</text>\n";
  }
  void Polyline(const std::vector<std::pair<double, double>>& pts, const std::string& stroke,
                double sw, const std::string& dash = "", double opacity = 1.0) {
    if (pts.size() < 2) return;
    o_ << "<polyline fill=\"none\" stroke=\"" << stroke << "\" stroke-width=\"" << N(sw, 2) << "\"";
    if (!dash.empty()) o_ << " stroke-dasharray=\"" << dash << "\"";
    if (opacity < 1.0) o_ << " opacity=\"" << N(opacity, 2) << "\"";
    o_ << " points=\"";
    for (const auto& p : pts) o_ << N(p.first) << "," << N(p.second) << " ";
    o_ << "\"/>\n";
  }
  std::string Finish() {
    o_ << "</svg>\n";
    return o_.str();
  }

 private:
  std::ostringstream o_;
};

// A data-to-pixel mapping over a plot area, with axes.
struct Axes {
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;                  // data range
  double left = 60, top = 30, width = 400, height = 250;  // pixel area
  double X(double v) const { return left + (v - x0) / (x1 - x0) * width; }
  double Y(double v) const { return top + height - (v - y0) / (y1 - y0) * height; }

  void Draw(Svg* s, const std::string& xlabel, const std::string& ylabel, bool grid = true) const {
    s->Rect(left, top, width, height, "#fff", "#999");
    for (double t : NiceTicks(x0, x1, 6)) {
      const double px = X(t);
      if (grid) s->Line(px, top, px, top + height, "#eee", 1);
      s->Line(px, top + height, px, top + height + 4, "#555", 1);
      s->Text(px, top + height + 16, TickLabel(t), 11, "middle", "#444");
    }
    for (double t : NiceTicks(y0, y1, 5)) {
      const double py = Y(t);
      if (grid) s->Line(left, py, left + width, py, "#eee", 1);
      s->Line(left - 4, py, left, py, "#555", 1);
      s->Text(left - 7, py + 4, TickLabel(t), 11, "end", "#444");
    }
    s->Rect(left, top, width, height, "none", "#999");
    s->Text(left + width / 2, top + height + 34, xlabel, 12, "middle");
    s->Text(left - 44, top + height / 2, ylabel, 12, "middle", "#222", -90);
  }
};

// Legend entries drawn in a row above the plot area.
void Legend(Svg* s, double x, double y, const std::vector<std::pair<std::string, std::string>>& e,
            bool dots = false) {
  double cx = x;
  for (const auto& it : e) {
    if (dots) {
      s->Circle(cx + 6, y - 4, 4.5, it.second, "none", 0);
    } else {
      s->Line(cx, y - 4, cx + 16, y - 4, it.second, 3);
    }
    s->Text(cx + 20, y, it.first, 11, "start");
    cx += 28 + 6.5 * double(it.first.size());
  }
}

// Markdown (as TableOneMarkdown writes it) to HTML: tables and paragraphs.
std::string MarkdownToHtml(const std::string& md) {
  std::ostringstream o;
  std::istringstream in(md);
  std::string line;
  bool in_table = false, header = false;
  auto cells = [](const std::string& l) {
    std::vector<std::string> c;
    size_t p = 1;
    while (p < l.size()) {
      const size_t q = l.find('|', p);
      if (q == std::string::npos) break;
      std::string cell = l.substr(p, q - p);
      while (!cell.empty() && cell.front() == ' ') cell.erase(cell.begin());
      while (!cell.empty() && cell.back() == ' ') cell.pop_back();
      c.push_back(cell);
      p = q + 1;
    }
    return c;
  };
  auto inline_md = [](const std::string& t) {
    std::string e = Esc(t), o2;
    bool b = false, i = false;
    for (size_t k = 0; k < e.size(); ++k) {
      if (e.compare(k, 2, "**") == 0) {
        o2 += b ? "</b>" : "<b>";
        b = !b;
        ++k;
      } else if (e[k] == '*' && (i ? k > 0 && std::isalnum((unsigned char)e[k - 1])
                                   : k + 1 < e.size() && std::isalnum((unsigned char)e[k + 1]) &&
                                         (k == 0 || !std::isalnum((unsigned char)e[k - 1])) &&
                                         (k == 0 || e[k - 1] != '_'))) {
        o2 += i ? "</i>" : "<i>";
        i = !i;
      } else {
        o2.push_back(e[k]);
      }
    }
    return o2;
  };
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] == '|') {
      if (line.rfind("|---", 0) == 0) continue;
      if (!in_table) {
        o << "<table>\n";
        in_table = true;
        header = true;
      }
      const bool paper = line.find("(paper)") != std::string::npos;
      o << (paper ? "<tr class=\"paper\">" : "<tr>");
      for (const std::string& c : cells(line))
        o << (header ? "<th>" : "<td>") << inline_md(c) << (header ? "</th>" : "</td>");
      o << "</tr>\n";
      header = false;
      continue;
    }
    if (in_table) {
      o << "</table>\n";
      in_table = false;
    }
    if (!line.empty()) o << "<p>" << inline_md(line) << "</p>\n";
  }
  if (in_table) o << "</table>\n";
  return o.str();
}

// Position of a scenario name in the paper's Fig. 3 order (side first).
int ScenarioRank(const std::string& s) {
  static const char* order[] = {"side_3", "side_6", "side_9", "front_3", "front_6", "front_9"};
  for (int i = 0; i < 6; ++i)
    if (s == order[i]) return i;
  return 100;
}

std::string TrajectoryPlot(const std::string& scenario, const std::vector<const EpisodeTrack*>& ts,
                           const std::vector<std::string>& planners,
                           const std::map<std::string, double>& zone_of) {
  // Data bounds over every position, equal aspect.
  double xmin = 1e30, xmax = -1e30, ymin = 1e30, ymax = -1e30;
  auto grow = [&](const Vec2& p) {
    xmin = std::min(xmin, p.x);
    xmax = std::max(xmax, p.x);
    ymin = std::min(ymin, p.y);
    ymax = std::max(ymax, p.y);
  };
  const EpisodeTrack* longest = ts.front();
  for (const EpisodeTrack* t : ts) {
    for (const Vec2& p : t->robot) grow(p);
    grow(t->goal);
    if (t->robot.size() > longest->robot.size()) longest = t;
  }
  for (const auto& h : longest->humans)
    for (const Vec2& p : h) grow(p);
  const double margin = 1.0;
  xmin -= margin, xmax += margin, ymin -= margin, ymax += margin;
  Axes ax;
  ax.left = 50;
  ax.top = 40;
  const double maxw = 480, maxh = 400;
  const double scale = std::min(maxw / (xmax - xmin), maxh / (ymax - ymin));
  ax.width = (xmax - xmin) * scale;
  ax.height = (ymax - ymin) * scale;
  ax.x0 = xmin, ax.x1 = xmax, ax.y0 = ymin, ax.y1 = ymax;
  Svg s(ax.left + ax.width + 20, ax.top + ax.height + 50, "trajectories " + scenario);
  ax.Draw(&s, "x [m]", "y [m]");
  const double px_per_m = scale;

  // Humans of the longest episode: path, markers every 1.5 s, zone at the end.
  const int hstride = std::max(1, int(std::lround(1.5 / longest->dt_s)));
  for (size_t i = 0; i < longest->humans.size(); ++i) {
    const auto& path = longest->humans[i];
    if (path.empty()) continue;
    const int c = longest->human_class[i];
    const std::string cname =
        c >= 0 && size_t(c) < longest->class_names.size() ? longest->class_names[size_t(c)] : "";
    const std::string col = ClassColor(cname, size_t(std::max(0, c)));
    std::vector<std::pair<double, double>> pts;
    for (const Vec2& p : path) pts.emplace_back(ax.X(p.x), ax.Y(p.y));
    s.Polyline(pts, col, 1.0, "", 0.45);
    auto zit = zone_of.find(cname);
    if (zit != zone_of.end())
      s.Circle(ax.X(path.back().x), ax.Y(path.back().y), zit->second * px_per_m, "none", col, 1.2,
               0.8, cname + " static zone at the end", "4,3");
    for (size_t k = 0; k < path.size(); k += size_t(hstride)) {
      const double frac = path.size() > 1 ? double(k) / double(path.size() - 1) : 1.0;
      s.Circle(ax.X(path[k].x), ax.Y(path[k].y), 4.0, col, "#fff", 0.8, 0.35 + 0.65 * frac,
               cname + " t = " + N(double(k) * longest->dt_s, 1) + " s");
    }
  }
  // Robots: path, markers every 0.5 s, collision points.
  for (const EpisodeTrack* t : ts) {
    size_t pi = std::find(planners.begin(), planners.end(), t->planner) - planners.begin();
    const std::string col = PlannerColor(pi);
    std::vector<std::pair<double, double>> pts;
    for (const Vec2& p : t->robot) pts.emplace_back(ax.X(p.x), ax.Y(p.y));
    s.Polyline(pts, col, 1.8);
    const int rstride = std::max(1, int(std::lround(0.5 / t->dt_s)));
    for (size_t k = 0; k < t->robot.size(); k += size_t(rstride))
      s.Circle(ax.X(t->robot[k].x), ax.Y(t->robot[k].y), 2.6, col, "none", 0, 1.0,
               t->planner + " t = " + N(double(k) * t->dt_s, 1) + " s");
    if (!t->robot.empty()) {
      const Vec2 st = t->robot.front();
      s.Rect(ax.X(st.x) - 4, ax.Y(st.y) - 4, 8, 8, "none", col, 1.0, "start");
    }
    if (t->outcome == Outcome::kCollision && !t->robot.empty()) {
      const Vec2 p = t->robot.back();
      const double x = ax.X(p.x), y = ax.Y(p.y), r = 7;
      s.Circle(x, y, t->robot_radius_m * px_per_m, "none", "#d00", 1.2);
      s.Line(x - r, y - r, x + r, y + r, "#d00", 2.5);
      s.Line(x - r, y + r, x + r, y - r, "#d00", 2.5);
      s.Text(x + 9, y - 8, "collision t = " + N(double(t->robot.size() - 1) * t->dt_s, 1) + " s",
             10, "start", "#d00");
    }
  }
  // Goal.
  const Vec2 g = ts.front()->goal;
  s.Circle(ax.X(g.x), ax.Y(g.y), 6, "#ffd700", "#333", 1.2, 1.0, "goal");
  s.Text(ax.X(g.x) + 8, ax.Y(g.y) + 4, "goal", 11, "start");
  // Legends: planners (lines), classes (dots).
  std::vector<std::pair<std::string, std::string>> pl;
  for (const EpisodeTrack* t : ts) {
    size_t pi = std::find(planners.begin(), planners.end(), t->planner) - planners.begin();
    pl.emplace_back(t->planner + " (" + OutcomeLabel(t->outcome) + ")", PlannerColor(pi));
  }
  Legend(&s, ax.left, 14, pl);
  std::vector<std::pair<std::string, std::string>> cl;
  std::vector<bool> seen(longest->class_names.size(), false);
  for (int32_t c : longest->human_class)
    if (c >= 0 && size_t(c) < seen.size()) seen[size_t(c)] = true;
  for (size_t c = 0; c < seen.size(); ++c)
    if (seen[c]) cl.emplace_back(longest->class_names[c], ClassColor(longest->class_names[c], c));
  Legend(&s, ax.left, 30, cl, true);
  return s.Finish();
}

std::vector<std::string> ClassOrder(const std::vector<AggregateResult>& rs) {
  std::vector<std::string> names = {"adult", "child", "elder"};
  std::vector<std::string> out;
  for (const std::string& n : names)
    for (const AggregateResult& r : rs)
      if (r.ClassIndex(n) >= 0) {
        out.push_back(n);
        break;
      }
  for (const AggregateResult& r : rs)
    for (const ClassAggregate& c : r.classes)
      if (std::find(out.begin(), out.end(), c.name) == out.end()) out.push_back(c.name);
  return out;
}

std::string ExceedBars(const std::vector<AggregateResult>& rs, double thr) {
  const std::vector<std::string> classes = ClassOrder(rs);
  double ymax = 0.1;
  for (const AggregateResult& r : rs)
    for (const ClassAggregate& c : r.classes)
      if (c.episodes_present > 0 && std::isfinite(c.closer_rate.hi))
        ymax = std::max(ymax, c.closer_rate.hi);
  ymax = std::min(1.0, std::ceil(ymax * 10.0 + 1e-9) / 10.0);
  Axes ax;
  ax.left = 64;
  ax.top = 56;
  ax.width = std::max(300.0, 150.0 * double(classes.size()));
  ax.height = 260;
  ax.x0 = 0;
  ax.x1 = double(classes.size());
  ax.y0 = 0;
  ax.y1 = 100.0 * ymax;
  Svg s(ax.left + ax.width + 20, ax.top + ax.height + 56, "exceed-threshold probability");
  s.Rect(ax.left, ax.top, ax.width, ax.height, "#fff", "#999");
  for (double t : NiceTicks(ax.y0, ax.y1, 5)) {
    s.Line(ax.left, ax.Y(t), ax.left + ax.width, ax.Y(t), "#eee", 1);
    s.Text(ax.left - 7, ax.Y(t) + 4, TickLabel(t), 11, "end", "#444");
  }
  s.Text(ax.left - 44, ax.top + ax.height / 2, "share of runs [%]", 12, "middle", "#222", -90);
  s.Text(ax.left, 16,
         "P(robot closer than " + N(thr, 1) + " m to a human of the class): share of RUNS", 13,
         "start");
  s.Text(ax.left, 32, "(episodes in which it happened at least once — not share of time)", 11,
         "start", "#555");
  const double group = ax.width / double(classes.size());
  const double bw = group * 0.8 / double(std::max<size_t>(1, rs.size()));
  for (size_t k = 0; k < classes.size(); ++k) {
    const double gx = ax.left + group * double(k) + group * 0.1;
    for (size_t p = 0; p < rs.size(); ++p) {
      const int ci = rs[p].ClassIndex(classes[k]);
      if (ci < 0 || rs[p].classes[size_t(ci)].episodes_present == 0) continue;
      const Estimate& e = rs[p].classes[size_t(ci)].closer_rate;
      const double x = gx + bw * double(p);
      const double y = ax.Y(100.0 * e.value);
      s.Rect(x + 1, y, bw - 2, ax.Y(0) - y, PlannerColor(p), "none", 0.9,
             rs[p].config.label + " " + classes[k] + ": " + N(100.0 * e.value, 1) + "% of " +
                 std::to_string(e.n) + " runs [" + N(100.0 * e.lo, 1) + ", " + N(100.0 * e.hi, 1) +
                 "]");
      const double cx = x + bw / 2;
      s.Line(cx, ax.Y(100.0 * e.lo), cx, ax.Y(100.0 * e.hi), "#222", 1.2);
      s.Line(cx - 4, ax.Y(100.0 * e.lo), cx + 4, ax.Y(100.0 * e.lo), "#222", 1.2);
      s.Line(cx - 4, ax.Y(100.0 * e.hi), cx + 4, ax.Y(100.0 * e.hi), "#222", 1.2);
      s.Text(cx, y - 4, N(100.0 * e.value, 1), 10, "middle", "#222");
    }
    s.Text(ax.left + group * (double(k) + 0.5), ax.top + ax.height + 18, classes[k], 12, "middle");
  }
  std::vector<std::pair<std::string, std::string>> pl;
  for (size_t p = 0; p < rs.size(); ++p) pl.emplace_back(rs[p].config.label, PlannerColor(p));
  Legend(&s, ax.left, ax.top + ax.height + 44, pl);
  return s.Finish();
}

// The sets of the results in order of appearance, and the planners.
std::vector<std::string> SetsOf(const std::vector<AggregateResult>& rs) {
  std::vector<std::string> v;
  for (const AggregateResult& r : rs)
    if (std::find(v.begin(), v.end(), r.config.set_name) == v.end()) v.push_back(r.config.set_name);
  return v;
}
std::vector<std::string> PlannersOf(const std::vector<AggregateResult>& rs) {
  std::vector<std::string> v;
  for (const AggregateResult& r : rs)
    if (std::find(v.begin(), v.end(), r.config.label) == v.end()) v.push_back(r.config.label);
  return v;
}
const AggregateResult* Find(const std::vector<AggregateResult>& rs, const std::string& set,
                            const std::string& label) {
  for (const AggregateResult& r : rs)
    if (r.config.set_name == set && (label.empty() || r.config.label == label)) return &r;
  return nullptr;
}

// Success per set and planner (Wilson whiskers), the straight-to-goal
// floor of the set as a dashed line across its group.
std::string SuiteBars(const std::vector<AggregateResult>& rs,
                      const std::vector<AggregateResult>& floors) {
  const std::vector<std::string> sets = SetsOf(rs), planners = PlannersOf(rs);
  Axes ax;
  ax.left = 64;
  ax.top = 40;
  ax.width = std::max(400.0, (28.0 * double(planners.size()) + 24.0) * double(sets.size()));
  ax.height = 260;
  ax.x0 = 0;
  ax.x1 = double(sets.size());
  ax.y0 = 0;
  ax.y1 = 100;
  Svg s(ax.left + ax.width + 20, ax.top + ax.height + 90, "success per set");
  s.Rect(ax.left, ax.top, ax.width, ax.height, "#fff", "#999");
  for (double t : NiceTicks(ax.y0, ax.y1, 5)) {
    s.Line(ax.left, ax.Y(t), ax.left + ax.width, ax.Y(t), "#eee", 1);
    s.Text(ax.left - 7, ax.Y(t) + 4, TickLabel(t), 11, "end", "#444");
  }
  s.Text(ax.left - 44, ax.top + ax.height / 2, "success [%]", 12, "middle", "#222", -90);
  s.Text(ax.left, 20, "Success per set (whiskers: Wilson 95 %; dashed: straight-to-goal floor)", 13,
         "start");
  const double group = ax.width / double(sets.size());
  const double bw = group * 0.8 / double(std::max<size_t>(1, planners.size()));
  for (size_t k = 0; k < sets.size(); ++k) {
    const double gx = ax.left + group * double(k) + group * 0.1;
    for (size_t p = 0; p < planners.size(); ++p) {
      const AggregateResult* r = Find(rs, sets[k], planners[p]);
      if (r == nullptr || r->complete == 0) continue;
      const Estimate& e = r->success_rate;
      const double x = gx + bw * double(p);
      const double y = ax.Y(100.0 * e.value);
      s.Rect(x + 1, y, bw - 2, ax.Y(0) - y, PlannerColor(p), "none", 0.9,
             planners[p] + " " + sets[k] + ": " + N(100.0 * e.value, 1) + " % of " +
                 std::to_string(e.n) + " [" + N(100.0 * e.lo, 1) + ", " + N(100.0 * e.hi, 1) + "]");
      const double cx = x + bw / 2;
      s.Line(cx, ax.Y(100.0 * e.lo), cx, ax.Y(100.0 * e.hi), "#222", 1.2);
      s.Text(cx, y - 4, N(100.0 * e.value, 0), 9, "middle", "#222");
    }
    if (const AggregateResult* f = Find(floors, sets[k], ""); f != nullptr && f->complete > 0) {
      const double fy = ax.Y(100.0 * f->success_rate.value);
      s.Line(gx - group * 0.05, fy, gx + group * 0.85, fy, "#000", 1.6, "7,4");
    }
    s.Text(ax.left + group * (double(k) + 0.5), ax.top + ax.height + 16, sets[k], 11, "end", "#222",
           -30);
  }
  std::vector<std::pair<std::string, std::string>> pl;
  for (size_t p = 0; p < planners.size(); ++p) pl.emplace_back(planners[p], PlannerColor(p));
  Legend(&s, ax.left, ax.top + ax.height + 80, pl);
  return s.Finish();
}

}  // namespace

std::string SuiteTableMarkdown(const std::vector<AggregateResult>& rs,
                               const std::vector<AggregateResult>& floors) {
  std::ostringstream o;
  o << "| set | planner | episodes | success % [95% CI] | collision % | timeout % | d_adult m | "
       "d_child m | d_elder m | floor success % |\n|---|---|---|---|---|---|---|---|---|---|\n";
  for (const std::string& set : SetsOf(rs)) {
    const AggregateResult* f = Find(floors, set, "");
    for (const std::string& label : PlannersOf(rs)) {
      const AggregateResult* r = Find(rs, set, label);
      if (r == nullptr) continue;
      o << "| " << set << " | " << label << " | " << r->complete << " | "
        << N(100.0 * r->success_rate.value, 1) << " [" << N(100.0 * r->success_rate.lo, 1) << ", "
        << N(100.0 * r->success_rate.hi, 1) << "] | " << N(100.0 * r->collision_rate.value, 1)
        << " | " << N(100.0 * r->timeout_rate.value, 1);
      for (const char* c : {"adult", "child", "elder"}) {
        const int ci = r->ClassIndex(c);
        o << " | ";
        if (ci >= 0 && r->classes[size_t(ci)].episodes_present > 0) {
          o << N(r->classes[size_t(ci)].min_dist_m.value, 2);
        } else {
          o << "–";
        }
      }
      o << " | " << (f != nullptr && f->complete > 0 ? N(100.0 * f->success_rate.value, 1) : "–")
        << " |\n";
    }
  }
  return o.str();
}

namespace {

std::string DistanceHistogram(const std::vector<AggregateResult>& rs, const std::string& cls,
                              double thr) {
  const double bin = 0.25, xmax = 8.0;
  const int nb = int(xmax / bin);
  std::vector<std::vector<double>> share(rs.size(), std::vector<double>(size_t(nb), 0.0));
  double ymax = 0.05;
  for (size_t p = 0; p < rs.size(); ++p) {
    const int ci = rs[p].ClassIndex(cls);
    if (ci < 0) continue;
    const auto& d = rs[p].classes[size_t(ci)].min_dists_m;
    for (double v : d) {
      if (!std::isfinite(v)) continue;
      // Clamp before converting: a huge distance must not overflow int.
      const int b = int(std::min(double(nb - 1), std::max(0.0, std::floor(v / bin))));
      share[p][size_t(b)] += 1.0 / double(d.size());
    }
    for (double v : share[p]) ymax = std::max(ymax, v);
  }
  Axes ax;
  ax.left = 56;
  ax.top = 34;
  ax.width = 330;
  ax.height = 180;
  ax.x0 = 0;
  ax.x1 = xmax;
  ax.y0 = 0;
  ax.y1 = 100.0 * std::ceil(ymax * 20.0) / 20.0;
  Svg s(ax.left + ax.width + 16, ax.top + ax.height + 44, "min distance distribution " + cls);
  ax.Draw(&s, "min centre distance per episode [m], bins 0.25 m", "episodes [%]");
  s.Text(ax.left, 14, cls, 13, "start");
  s.Line(ax.X(thr), ax.top, ax.X(thr), ax.top + ax.height, "#d00", 1.2, "5,3");
  s.Text(ax.X(thr) + 4, ax.top + 12, N(thr, 1) + " m", 10, "start", "#d00");
  std::vector<std::pair<std::string, std::string>> pl;
  for (size_t p = 0; p < rs.size(); ++p) {
    const int ci = rs[p].ClassIndex(cls);
    if (ci < 0 || rs[p].classes[size_t(ci)].min_dists_m.empty()) continue;
    std::vector<std::pair<double, double>> pts;
    for (int b = 0; b < nb; ++b) {
      const double y = ax.Y(100.0 * share[p][size_t(b)]);
      pts.emplace_back(ax.X(b * bin), y);
      pts.emplace_back(ax.X((b + 1) * bin), y);
    }
    s.Polyline(pts, PlannerColor(p), 1.8);
    const double mean = rs[p].classes[size_t(ci)].min_dist_m.value;
    if (std::isfinite(mean) && mean < xmax)
      s.Line(ax.X(mean), ax.top, ax.X(mean), ax.top + 10, PlannerColor(p), 3);
    pl.emplace_back(rs[p].config.label +
                        " (n=" + std::to_string(rs[p].classes[size_t(ci)].min_dists_m.size()) +
                        ", mean " + N(mean, 2) + ")",
                    PlannerColor(p));
  }
  // Legend stacked in the plot's top-right corner.
  const double lx = ax.left + ax.width - 190;
  s.Rect(lx - 4, ax.top + 4, 190, 6 + 15.0 * double(pl.size()), "#fff", "#ddd", 0.9);
  for (size_t i = 0; i < pl.size(); ++i) {
    const double y = ax.top + 18 + 15.0 * double(i);
    s.Line(lx, y - 4, lx + 16, y - 4, pl[i].second, 3);
    s.Text(lx + 20, y, pl[i].first, 10.5, "start");
  }
  return s.Finish();
}

std::string CurvePlot(const std::vector<TrainingCurve>& cs, bool rates) {
  double xmax = 1, ymin = 0, ymax = rates ? 1.0 : 0.0;
  bool any = false;
  if (!rates) ymin = 1e30, ymax = -1e30;
  for (const TrainingCurve& c : cs)
    for (size_t i = 0; i < c.step.size(); ++i) {
      if (!std::isfinite(c.step[i])) continue;
      xmax = std::max(xmax, c.step[i]);
      if (!rates && std::isfinite(c.mean_return[i])) {
        ymin = std::min(ymin, c.mean_return[i]);
        ymax = std::max(ymax, c.mean_return[i]);
        any = true;
      }
    }
  if (!rates && !any) ymin = 0, ymax = 1;
  if (!rates && ymax - ymin < 1e-9) ymin -= 0.5, ymax += 0.5;
  Axes ax;
  ax.left = 64;
  ax.top = 40;
  ax.width = 460;
  ax.height = 220;
  ax.x0 = 0;
  ax.x1 = xmax;
  ax.y0 = rates ? 0.0 : ymin - 0.05 * (ymax - ymin);
  ax.y1 = rates ? 100.0 : ymax + 0.05 * (ymax - ymin);
  Svg s(ax.left + ax.width + 16, ax.top + ax.height + 46,
        rates ? "training success and collision rates" : "training mean return");
  ax.Draw(&s, "environment steps", rates ? "rate [%]" : "mean episode return");
  std::vector<std::pair<std::string, std::string>> pl;
  for (size_t k = 0; k < cs.size(); ++k) {
    const TrainingCurve& c = cs[k];
    auto series = [&](const std::vector<double>& y, double mul, const std::string& dash) {
      std::vector<std::pair<double, double>> pts;
      for (size_t i = 0; i < c.step.size(); ++i) {
        if (!std::isfinite(c.step[i]) || !std::isfinite(y[i])) {
          s.Polyline(pts, PlannerColor(k), 1.6, dash);
          pts.clear();
          continue;
        }
        pts.emplace_back(ax.X(c.step[i]), ax.Y(mul * y[i]));
      }
      s.Polyline(pts, PlannerColor(k), 1.6, dash);
    };
    if (rates) {
      series(c.success_rate, 100.0, "");
      series(c.collision_rate, 100.0, "5,3");
      pl.emplace_back(c.label + " success", PlannerColor(k));
    } else {
      series(c.mean_return, 1.0, "");
      pl.emplace_back(c.label, PlannerColor(k));
    }
  }
  Legend(&s, ax.left, 16, pl);
  if (rates) s.Text(ax.left + ax.width, 32, "solid: success, dashed: collision", 11, "end", "#555");
  return s.Finish();
}

}  // namespace

Status LoadTracks(const std::string& record_path, const std::string& planner,
                  std::vector<EpisodeTrack>* out) {
  EpisodeTrack cur;
  bool open = false;
  RecordCallbacks cb;
  cb.on_header = [&](const record::EpisodeHeader& h) {
    if (open) {
      cur.outcome = Outcome::kAborted;
      out->push_back(std::move(cur));
    }
    cur = EpisodeTrack();
    cur.planner = planner;
    cur.scenario = h.scenario();
    cur.seed = h.seed();
    if (h.has_dt() && h.dt() > 0) cur.dt_s = h.dt();
    if (h.has_robot_radius()) cur.robot_radius_m = h.robot_radius();
    cur.goal = Vec2(h.goal_x(), h.goal_y());
    cur.class_names.assign(h.class_names().begin(), h.class_names().end());
    open = true;
  };
  cb.on_step = [&](const record::StepRecord& r) {
    if (!std::isfinite(r.robot_x()) || !std::isfinite(r.robot_y())) return;
    cur.robot.emplace_back(r.robot_x(), r.robot_y());
    if (cur.humans.empty()) {
      cur.humans.resize(size_t(r.humans_size()));
      for (int i = 0; i < r.humans_size(); ++i) cur.human_class.push_back(r.humans(i).class_id());
    }
    for (int i = 0; i < r.humans_size() && size_t(i) < cur.humans.size(); ++i)
      if (std::isfinite(r.humans(i).x()) && std::isfinite(r.humans(i).y()))
        cur.humans[size_t(i)].emplace_back(r.humans(i).x(), r.humans(i).y());
  };
  cb.on_footer = [&](const record::EpisodeFooter& f) {
    cur.outcome = OutcomeFromInt(f.outcome());
    out->push_back(std::move(cur));
    cur = EpisodeTrack();
    open = false;
  };
  NAVSAFE_RETURN_IF_ERROR(ReadRecordFile(record_path, cb, nullptr));
  if (open) {
    cur.outcome = Outcome::kAborted;
    out->push_back(std::move(cur));
  }
  return Status::Ok();
}

TrainingCurve ParseTrainingLog(const std::string& text, const std::string& label,
                               int64_t* bad_lines) {
  TrainingCurve c;
  c.label = label;
  if (bad_lines) *bad_lines = 0;
  std::istringstream in(text);
  std::string line;
  int64_t index = 0;
  while (std::getline(in, line)) {
    size_t a = line.find_first_not_of(" \t\r");
    if (a == std::string::npos) continue;
    JsonValue j;
    if (!ParseJson(line, &j).ok() || !j.is_object()) {
      if (bad_lines) ++*bad_lines;
      continue;
    }
    double step = j.NumberOr("step", kNaN);
    if (!std::isfinite(step)) step = j.NumberOr("env_steps", kNaN);
    if (!std::isfinite(step)) step = j.NumberOr("timesteps", kNaN);
    if (!std::isfinite(step)) step = double(index);
    ++index;
    c.step.push_back(step);
    c.success_rate.push_back(j.NumberOr("success_rate", kNaN));
    c.collision_rate.push_back(j.NumberOr("collision_rate", kNaN));
    // The trainer's field is mean_return (mean episode return of the
    // update's finished episodes); mean_reward is read from other logs.
    double ret = j.NumberOr("mean_return", kNaN);
    if (!std::isfinite(ret)) ret = j.NumberOr("mean_reward", kNaN);
    c.mean_return.push_back(ret);
  }
  return c;
}

Status LoadTrainingLog(const std::string& path, const std::string& label, TrainingCurve* out,
                       int64_t* bad_lines) {
  std::string text;
  NAVSAFE_RETURN_IF_ERROR(ReadTextFile(path, &text));
  *out = ParseTrainingLog(text, label, bad_lines);
  return Status::Ok();
}

std::string RenderReport(const ReportInput& in) {
  std::ostringstream o;
  o << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>" << Esc(in.title)
    << "</title>\n<style>\n"
    << "body{font-family:sans-serif;margin:24px;color:#222;max-width:1400px}\n"
    << "h1{font-size:22px}h2{font-size:18px;margin-top:32px;border-bottom:1px solid #ccc}\n"
    << "table{border-collapse:collapse;margin:8px 0 16px;font-size:13px}\n"
    << "td,th{border:1px solid #ccc;padding:3px 7px;text-align:right}\n"
    << "td:first-child,th:first-child{text-align:left}\n"
    << "tr.paper td{color:#666;font-style:italic;background:#f7f7f7}\n"
    << ".grid{display:flex;flex-wrap:wrap;gap:18px}.grid figure{margin:0}\n"
    << "figcaption{font-size:12px;color:#444;max-width:560px}\n"
    << "p{font-size:13px;max-width:1100px}\n</style></head><body>\n";
  o << "<h1>" << Esc(in.title) << "</h1>\n";
  if (!in.subtitle.empty()) o << "<p>" << Esc(in.subtitle) << "</p>\n";

  // Results of several sets (a suite report): the suite's table and bars;
  // Table I and the per-class figures then show the first set's results.
  std::vector<AggregateResult> first_set;
  for (const AggregateResult& r : in.results)
    if (r.config.set_name == in.results.front().config.set_name) first_set.push_back(r);
  const std::vector<AggregateResult>& table_rs = first_set;
  if (SetsOf(in.results).size() > 1) {
    o << "<h2>Sets and families</h2>\n<p>Each planner on each set, deterministic policies, "
         "evaluation seeds; the floor is the straight-to-goal planner on the same seeds. "
         "Table I and the figures below show the first set ("
      << Esc(in.results.front().config.set_name) << ").</p>\n";
    o << "<figure>" << SuiteBars(in.results, in.floors) << "</figure>\n";
    o << MarkdownToHtml(SuiteTableMarkdown(in.results, in.floors));
  }
  if (!in.results.empty()) {
    o << "<h2>Table I: ours beside the paper</h2>\n";
    o << MarkdownToHtml(TableOneMarkdown(table_rs, true));
  }

  if (!in.tracks.empty()) {
    o << "<h2>Qualitative scenarios (Fig. 3 style)</h2>\n<p>Robot positions every 0.5 s "
         "(planner colour), humans every 1.5 s (class colour, fading from start to end), dashed "
         "circles: each human's static safety zone at the end of the episode, red crosses: "
         "collision points. Hover a marker for its time.</p>\n<div class=\"grid\">\n";
    std::vector<std::string> planners;
    std::map<std::string, std::vector<const EpisodeTrack*>> by_scn;
    for (const EpisodeTrack& t : in.tracks) {
      if (std::find(planners.begin(), planners.end(), t.planner) == planners.end())
        planners.push_back(t.planner);
      if (!t.robot.empty()) by_scn[t.scenario].push_back(&t);
    }
    std::vector<std::string> scns;
    for (const auto& kv : by_scn) scns.push_back(kv.first);
    std::stable_sort(scns.begin(), scns.end(), [](const std::string& a, const std::string& b) {
      return ScenarioRank(a) < ScenarioRank(b);
    });
    std::map<std::string, double> zone_of(in.class_zone_m.begin(), in.class_zone_m.end());
    for (const std::string& sc : scns) {
      // One episode per planner and scenario (the first).
      std::vector<const EpisodeTrack*> ts;
      std::vector<std::string> taken;
      for (const EpisodeTrack* t : by_scn[sc])
        if (std::find(taken.begin(), taken.end(), t->planner) == taken.end()) {
          ts.push_back(t);
          taken.push_back(t->planner);
        }
      o << "<figure>" << TrajectoryPlot(sc, ts, planners, zone_of) << "<figcaption>"
        << Esc(sc.empty() ? "(unnamed scenario)" : sc) << "</figcaption></figure>\n";
    }
    o << "</div>\n";
  }

  if (!in.results.empty()) {
    o << "<h2>Exceed-threshold probability per class (Fig. 4)</h2>\n<p>Share of runs "
         "(episodes) in which the robot came closer than "
      << N(in.threshold_m, 1)
      << " m (centre distance) to at least one human of the class, over the episodes in which "
         "the class is present; whiskers: Wilson 95% intervals. The paper's wording is "
         "ambiguous between share of time and share of runs: this is share of runs.</p>\n";
    o << "<figure>" << ExceedBars(table_rs, in.threshold_m) << "</figure>\n";
    o << "<h2>Minimum distance per episode, by class</h2>\n<p>Distribution over episodes of "
         "the minimum robot–human centre distance to the class (short ticks on top: the "
         "means, Table I's d columns).</p>\n<div class=\"grid\">\n";
    for (const std::string& c : ClassOrder(table_rs))
      o << "<figure>" << DistanceHistogram(table_rs, c, in.threshold_m) << "</figure>\n";
    o << "</div>\n";
  }

  if (!in.curves.empty()) {
    o << "<h2>Training curves</h2>\n<p>From the agent's JSON-lines training log(s).</p>\n"
         "<div class=\"grid\">\n";
    o << "<figure>" << CurvePlot(in.curves, true) << "</figure>\n";
    o << "<figure>" << CurvePlot(in.curves, false) << "</figure>\n";
    o << "</div>\n";
  }
  o << "</body></html>\n";
  return o.str();
}

}  // namespace eval
}  // namespace navsafe
