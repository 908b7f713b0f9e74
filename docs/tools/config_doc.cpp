// navsafe-config-doc: writes docs/configuration.md from the comments of the
// protobuf definitions, so that the configuration reference cannot drift
// from the code.
//
// Input: a FileDescriptorSet written by
//   protoc --include_source_info --include_imports --descriptor_set_out=SET ...
// (the source info carries the comments and line spans). Output: one
// Markdown page with a section per .proto file, a table per message (field,
// type, default, meaning) and per enum (value, number, meaning).
//
//   navsafe-config-doc --descriptor-set SET (--out FILE | --check FILE)
//                      VIRTUAL=LABEL...
// VIRTUAL is the import path of a file to document ("navsafe/config.proto"),
// LABEL the repository path printed in its heading. --check compares FILE
// with what would be written and exits 1 when they differ (a stale page).
// Exit status 2: bad command line or unreadable input.
//
// Comment conventions understood: a leading comment describes the element
// below it; a trailing comment on the same line is appended; a field with
// no comment directly below a commented field of its name family (no blank
// line between; see SameFamily) is described by that field's comment
// ("see `v_min_mps`"), as in
//   // Linear velocity command range [m/s].
//   optional double v_min_mps = 2;
//   optional double v_max_mps = 3;
//
// Single-threaded; output is deterministic (no timestamps, no absolute paths).
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>

#include "navsafe/common/cli_app.h"

namespace {

namespace pb = google::protobuf;

struct Options {
  std::string descriptor_set;
  std::string out_path;
  std::string check_path;
  std::vector<std::pair<std::string, std::string>> files;  // virtual, label
};

// The command line into `o`; -1 to go on, else the exit code (2: a bad
// command line).
int ParseArgs(int argc, char** argv, Options* o) {
  namespace cli = navsafe::cli;
  CLI::App app("Writes (or checks) docs/configuration.md from the config .proto files.",
               "navsafe-config-doc");
  cli::Configure(&app);
  cli::AddString(&app, "--descriptor-set", &o->descriptor_set,
                 "protoc --descriptor_set_out with --include_imports --include_source_info", "SET")
      ->required();
  CLI::Option* out = cli::AddString(&app, "--out", &o->out_path, "Write the page here", "FILE");
  CLI::Option* check = cli::AddString(&app, "--check", &o->check_path,
                                      "Fail when this file differs from the page", "FILE");
  out->excludes(check);
  std::vector<std::string> files;
  app.add_option("files", files, "The .proto files to document, as VIRTUAL=LABEL")
      ->type_name("VIRTUAL=LABEL")
      ->required();
  const int rc = cli::Parse(&app, argc, argv);
  if (rc >= 0) return rc;
  if (o->out_path.empty() && o->check_path.empty()) {
    return cli::UsageError(&app, "give --out FILE or --check FILE");
  }
  for (const std::string& a : files) {
    const size_t eq = a.find('=');
    if (eq == std::string::npos || eq == 0) {
      return cli::UsageError(&app, "'" + a + "' is not VIRTUAL=LABEL");
    }
    o->files.emplace_back(a.substr(0, eq), a.substr(eq + 1));
  }
  return -1;
}

// ------------------------------------------------------------- comments --

// Trims each line, drops empty leading/trailing lines, joins with spaces.
std::string OneLine(const std::string& comment) {
  std::istringstream in(comment);
  std::string line, out;
  while (std::getline(in, line)) {
    const size_t b = line.find_first_not_of(" \t");
    if (b == std::string::npos) continue;
    const size_t e = line.find_last_not_of(" \t\r");
    if (!out.empty()) out += ' ';
    out += line.substr(b, e - b + 1);
  }
  return out;
}

std::vector<std::string> Tokens(const std::string& name) {
  std::vector<std::string> t;
  std::istringstream in(name);
  std::string part;
  while (std::getline(in, part, '_')) t.push_back(part);
  return t;
}

// Names of one family, e.g. v_min_mps / v_max_mps, weight_desired /
// weight_social: as many '_' tokens, the first equal, exactly one differing.
bool SameFamily(const std::string& a, const std::string& b) {
  const std::vector<std::string> ta = Tokens(a), tb = Tokens(b);
  if (ta.size() != tb.size() || ta.size() < 2 || ta[0] != tb[0]) return false;
  int diff = 0;
  for (size_t i = 0; i < ta.size(); ++i) diff += ta[i] != tb[i] ? 1 : 0;
  return diff == 1;
}

// Markdown table cells: '|' would end the cell.
std::string CellEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '|') {
      out += "\\|";
    } else {
      out += c;
    }
  }
  return out;
}

struct Comments {
  std::string text;  // leading + trailing, one line
  bool has_leading = false;
  int start_line = -1;  // 0-based span
  int end_line = -1;
};

template <class D>
Comments CommentsOf(const D* d) {
  Comments c;
  pb::SourceLocation loc;
  if (!d->GetSourceLocation(&loc)) return c;
  const std::string lead = OneLine(loc.leading_comments);
  const std::string trail = OneLine(loc.trailing_comments);
  c.has_leading = !lead.empty();
  c.text = lead;
  if (!trail.empty()) c.text += (c.text.empty() ? "" : " ") + trail;
  c.start_line = loc.start_line;
  c.end_line = loc.end_line;
  return c;
}

// The comment block above `syntax = ...` (path [12] of FileDescriptorProto),
// kept as paragraphs: blank comment lines separate them.
std::string FileComment(const pb::FileDescriptor* f) {
  pb::FileDescriptorProto fdp;
  f->CopySourceCodeInfoTo(&fdp);
  for (const auto& loc : fdp.source_code_info().location()) {
    if (loc.path_size() == 1 && loc.path(0) == 12) {
      std::string all;
      for (const auto& d : loc.leading_detached_comments()) all += d + "\n";
      all += loc.leading_comments();
      // Paragraphs: split on empty lines.
      std::istringstream in(all);
      std::string line, para, out;
      auto flush = [&]() {
        if (!para.empty()) out += para + "\n\n";
        para.clear();
      };
      while (std::getline(in, line)) {
        const size_t b = line.find_first_not_of(" \t");
        if (b == std::string::npos) {
          flush();
          continue;
        }
        const size_t e = line.find_last_not_of(" \t\r");
        if (!para.empty()) para += ' ';
        para += line.substr(b, e - b + 1);
      }
      flush();
      return out;
    }
  }
  return "";
}

// -------------------------------------------------------------- helpers --

// GitHub's heading anchor: lower case, keep [a-z0-9_-], spaces to '-'.
std::string Slug(const std::string& heading) {
  std::string s;
  for (char c : heading) {
    const unsigned char u = static_cast<unsigned char>(c);
    if (std::isalnum(u) || c == '_' || c == '-') {
      s += static_cast<char>(std::tolower(u));
    } else if (c == ' ') {
      s += '-';
    }
  }
  return s;
}

std::string MessageHeading(const pb::Descriptor* m) { return "message " + m->full_name(); }
std::string EnumHeading(const pb::EnumDescriptor* e) { return "enum " + e->full_name(); }

// Shortest decimal that reads back as the same double.
// "1e-05" → "1e-5", "1e+20" → "1e20".
std::string TidyExponent(const std::string& s) {
  const size_t e = s.find('e');
  if (e == std::string::npos) return s;
  std::string mant = s.substr(0, e), exp = s.substr(e + 1), sign;
  if (!exp.empty() && (exp[0] == '+' || exp[0] == '-')) {
    if (exp[0] == '-') sign = "-";
    exp = exp.substr(1);
  }
  while (exp.size() > 1 && exp[0] == '0') exp = exp.substr(1);
  return mant + "e" + sign + exp;
}

// Shortest decimal that reads back as the same double; integers in full.
std::string FormatDouble(double v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  if (std::isnan(v)) return "nan";
  char buf[64];
  if (v == std::floor(v) && std::fabs(v) < 1e15) {
    std::snprintf(buf, sizeof(buf), "%.0f", v);
    return buf;
  }
  for (int p = 1; p <= 17; ++p) {
    std::snprintf(buf, sizeof(buf), "%.*g", p, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return TidyExponent(buf);
}

std::string FormatFloat(float v) {
  char buf[64];
  for (int p = 1; p <= 9; ++p) {
    std::snprintf(buf, sizeof(buf), "%.*g", p, static_cast<double>(v));
    if (std::strtof(buf, nullptr) == v) break;
  }
  return TidyExponent(buf);
}

std::string Quote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

// The value a reader sees when the field is absent (explicit default or the
// type's zero).
std::string DefaultOf(const pb::FieldDescriptor* f) {
  if (f->is_repeated()) return "[]";
  switch (f->cpp_type()) {
    case pb::FieldDescriptor::CPPTYPE_INT32:
      return std::to_string(f->default_value_int32());
    case pb::FieldDescriptor::CPPTYPE_INT64:
      return std::to_string(f->default_value_int64());
    case pb::FieldDescriptor::CPPTYPE_UINT32:
      return std::to_string(f->default_value_uint32());
    case pb::FieldDescriptor::CPPTYPE_UINT64:
      return std::to_string(f->default_value_uint64());
    case pb::FieldDescriptor::CPPTYPE_DOUBLE:
      return FormatDouble(f->default_value_double());
    case pb::FieldDescriptor::CPPTYPE_FLOAT:
      return FormatFloat(f->default_value_float());
    case pb::FieldDescriptor::CPPTYPE_BOOL:
      return f->default_value_bool() ? "true" : "false";
    case pb::FieldDescriptor::CPPTYPE_ENUM:
      return f->default_value_enum()->name();
    case pb::FieldDescriptor::CPPTYPE_STRING:
      if (f->type() == pb::FieldDescriptor::TYPE_BYTES) {
        return f->default_value_string().empty() ? "empty" : "(bytes)";
      }
      return Quote(f->default_value_string());
    case pb::FieldDescriptor::CPPTYPE_MESSAGE:
      return "—";
  }
  return "?";
}

// ------------------------------------------------------------ the writer --

// A top-level message or enum of a file (exactly one pointer set).
struct TopLevel {
  int line = 0;
  const pb::Descriptor* message = nullptr;
  const pb::EnumDescriptor* enumeration = nullptr;
};

// Messages and enums in the order they appear in the .proto file.
std::vector<TopLevel> InSourceOrder(const pb::FileDescriptor* f) {
  std::vector<TopLevel> all;
  for (int i = 0; i < f->message_type_count(); ++i) {
    TopLevel t;
    t.message = f->message_type(i);
    t.line = CommentsOf(t.message).start_line;
    all.push_back(t);
  }
  for (int i = 0; i < f->enum_type_count(); ++i) {
    TopLevel t;
    t.enumeration = f->enum_type(i);
    t.line = CommentsOf(t.enumeration).start_line;
    all.push_back(t);
  }
  std::stable_sort(all.begin(), all.end(),
                   [](const TopLevel& a, const TopLevel& b) { return a.line < b.line; });
  return all;
}

class DocWriter {
 public:
  explicit DocWriter(const std::set<std::string>& documented) : documented_(documented) {}

  // Records which fields use each message/enum ("Used in" lines).
  void IndexUses(const pb::Descriptor* m) {
    for (int i = 0; i < m->field_count(); ++i) {
      const pb::FieldDescriptor* f = m->field(i);
      const std::string where = "`" + m->name() + "." + f->name() + "`";
      if (f->message_type() != nullptr) uses_[f->message_type()->full_name()].push_back(where);
      if (f->enum_type() != nullptr) uses_[f->enum_type()->full_name()].push_back(where);
    }
    for (int i = 0; i < m->nested_type_count(); ++i) IndexUses(m->nested_type(i));
  }

  void File(const pb::FileDescriptor* f, const std::string& label) {
    out_ << "## " << label << "\n\n";
    out_ << "Package `" << f->package() << "`.\n\n";
    out_ << FileComment(f);
    for (const TopLevel& t : InSourceOrder(f)) {
      if (t.message != nullptr) {
        Message(t.message);
      } else {
        Enum(t.enumeration);
      }
    }
  }

  void Toc(const pb::FileDescriptor* f, const std::string& label) {
    toc_ << "- [" << label << "](#" << Slug(label) << "):";
    bool first = true;
    auto item = [&](const std::string& name, const std::string& heading) {
      toc_ << (first ? " " : ", ") << "[" << name << "](#" << Slug(heading) << ")";
      first = false;
    };
    for (const TopLevel& t : InSourceOrder(f)) {
      if (t.message != nullptr) {
        item(t.message->name(), MessageHeading(t.message));
      } else {
        item(t.enumeration->name(), EnumHeading(t.enumeration));
      }
    }
    toc_ << "\n";
  }

  std::string toc() const { return toc_.str(); }
  std::string body() const { return out_.str(); }

 private:
  std::string TypeCell(const pb::FieldDescriptor* f) const {
    std::string t;
    if (f->message_type() != nullptr) {
      t = Link(f->message_type()->full_name(), f->message_type()->name(),
               MessageHeading(f->message_type()), f->message_type()->file()->name());
    } else if (f->enum_type() != nullptr) {
      t = Link(f->enum_type()->full_name(), f->enum_type()->name(), EnumHeading(f->enum_type()),
               f->enum_type()->file()->name());
    } else {
      t = f->type_name();
    }
    if (f->is_repeated()) return "repeated " + t;
    return t;
  }

  std::string Link(const std::string& full, const std::string& name, const std::string& heading,
                   const std::string& file) const {
    if (documented_.count(file) == 0) return "`" + full + "`";
    return "[" + name + "](#" + Slug(heading) + ")";
  }

  void UsedIn(const std::string& full_name) {
    auto it = uses_.find(full_name);
    if (it == uses_.end()) return;
    out_ << "Used in: ";
    for (size_t i = 0; i < it->second.size(); ++i) out_ << (i ? ", " : "") << it->second[i];
    out_ << ".\n\n";
  }

  void Enum(const pb::EnumDescriptor* e) {
    out_ << "### " << EnumHeading(e) << "\n\n";
    const Comments c = CommentsOf(e);
    if (!c.text.empty()) out_ << c.text << "\n\n";
    UsedIn(e->full_name());
    out_ << "| value | number | meaning |\n|---|---|---|\n";
    for (int i = 0; i < e->value_count(); ++i) {
      const pb::EnumValueDescriptor* v = e->value(i);
      out_ << "| `" << v->name() << "` | " << v->number() << " | " << CellEscape(CommentsOf(v).text)
           << " |\n";
    }
    out_ << "\n";
  }

  void Message(const pb::Descriptor* m) {
    out_ << "### " << MessageHeading(m) << "\n\n";
    const Comments c = CommentsOf(m);
    if (!c.text.empty()) out_ << c.text << "\n\n";
    UsedIn(m->full_name());
    if (m->field_count() == 0) {
      out_ << "(no fields)\n\n";
    } else {
      out_ << "| field | type | default | meaning |\n|---|---|---|---|\n";
      // Group head: the last commented field directly above (no blank line).
      std::string group_head;
      int prev_end = -2;
      for (int i = 0; i < m->field_count(); ++i) {
        const pb::FieldDescriptor* f = m->field(i);
        const Comments fc = CommentsOf(f);
        std::string meaning = fc.text;
        if (fc.has_leading) {
          group_head = f->name();
        } else if (!group_head.empty() && fc.start_line == prev_end + 1 &&
                   SameFamily(group_head, f->name())) {
          meaning = "See `" + group_head + "`." + (meaning.empty() ? "" : " " + meaning);
        } else {
          group_head.clear();
        }
        prev_end = fc.end_line;
        out_ << "| `" << f->name() << "` | " << TypeCell(f) << " | " << CellEscape(DefaultOf(f))
             << " | " << CellEscape(meaning) << " |\n";
      }
      out_ << "\n";
    }
    for (int i = 0; i < m->enum_type_count(); ++i) Enum(m->enum_type(i));
    for (int i = 0; i < m->nested_type_count(); ++i) Message(m->nested_type(i));
  }

  const std::set<std::string>& documented_;
  std::map<std::string, std::vector<std::string>> uses_;
  std::ostringstream out_;
  std::ostringstream toc_;
};

bool ReadFile(const std::string& path, std::string* out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::ostringstream ss;
  ss << in.rdbuf();
  *out = ss.str();
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  if (const int rc = ParseArgs(argc, argv, &o); rc >= 0) return rc;
  std::string raw;
  if (!ReadFile(o.descriptor_set, &raw)) {
    std::cerr << "navsafe-config-doc: cannot read descriptor set '" << o.descriptor_set << "'\n";
    return 2;
  }
  pb::FileDescriptorSet set;
  if (!set.ParseFromString(raw)) {
    std::cerr << "navsafe-config-doc: '" << o.descriptor_set
              << "' is not a FileDescriptorSet (protoc --descriptor_set_out)\n";
    return 2;
  }
  // protoc --include_imports lists dependencies first, so BuildFile succeeds
  // in order.
  pb::DescriptorPool pool;
  for (const auto& fdp : set.file()) {
    if (pool.BuildFile(fdp) == nullptr) {
      std::cerr << "navsafe-config-doc: cannot build descriptor of '" << fdp.name() << "'\n";
      return 2;
    }
  }
  std::set<std::string> documented;
  std::vector<const pb::FileDescriptor*> files;
  for (const auto& [virt, label] : o.files) {
    const pb::FileDescriptor* f = pool.FindFileByName(virt);
    if (f == nullptr) {
      std::cerr << "navsafe-config-doc: '" << virt << "' is not in the descriptor set\n";
      return 2;
    }
    pb::FileDescriptorProto probe;
    f->CopySourceCodeInfoTo(&probe);
    if (probe.source_code_info().location_size() == 0) {
      std::cerr << "navsafe-config-doc: '" << virt
                << "' has no source info (run protoc with --include_source_info)\n";
      return 2;
    }
    documented.insert(virt);
    files.push_back(f);
  }

  DocWriter w(documented);
  for (const pb::FileDescriptor* f : files) {
    for (int i = 0; i < f->message_type_count(); ++i) w.IndexUses(f->message_type(i));
  }
  for (size_t i = 0; i < files.size(); ++i) w.Toc(files[i], o.files[i].second);
  for (size_t i = 0; i < files.size(); ++i) w.File(files[i], o.files[i].second);

  std::ostringstream page;
  page << "# Configuration reference\n\n"
       << "<!-- Generated from the .proto files by docs/tools/config_doc.cpp; do not edit.\n"
       << "     Regenerate: cmake --build build --target docs-config -->\n\n"
       << "Every navsafe config file is one protobuf message, written in text format\n"
       << "(`.pbtxt`) or JSON (`.json`): an environment (`EnvConfig`, `configs/profiles/`),\n"
       << "a scenario (`Scenario`, `configs/scenarios/`), a server (`ServerConfig`) and a\n"
       << "learner (`AgentConfig`). A field left out takes the default listed here; the\n"
       << "loaders validate every field and name the file, the field and the bad value on\n"
       << "error. This page is generated from the comments of the `.proto` files by a build\n"
       << "step, and `ctest -R docs_configuration_fresh` fails when it is stale.\n\n"
       << "Fields of message type nest in text format as `world { dt_s: 0.1 }`; repeated\n"
       << "fields repeat (`classes { ... } classes { ... }`) or take a list\n"
       << "(`stage_humans: [7, 10]`); enums are written by name (`variant: VARIANT_DZ`).\n"
       << "Units are in the field names and comments (`_m`, `_s`, `_mps`, `_rad`).\n\n"
       << "## Contents\n\n"
       << w.toc() << "\n"
       << w.body();
  std::string text = page.str();
  while (text.size() >= 2 && text[text.size() - 1] == '\n' && text[text.size() - 2] == '\n') {
    text.pop_back();
  }

  if (!o.check_path.empty()) {
    std::string current;
    if (!ReadFile(o.check_path, &current)) {
      std::cerr << "navsafe-config-doc: '" << o.check_path << "' is missing; generate it with "
                << "`cmake --build <build dir> --target docs-config`\n";
      return 1;
    }
    if (current != text) {
      std::istringstream a(current), b(text);
      std::string la, lb;
      int line = 1;
      while (true) {
        const bool ga = static_cast<bool>(std::getline(a, la));
        const bool gb = static_cast<bool>(std::getline(b, lb));
        if (!ga && !gb) break;
        if (!ga || !gb || la != lb) {
          std::cerr << o.check_path << ":" << line
                    << ": stale\n  on disk:   " << (ga ? la : "(end of file)")
                    << "\n  generated: " << (gb ? lb : "(end of file)") << "\n";
          break;
        }
        ++line;
      }
      std::cerr << "navsafe-config-doc: '" << o.check_path
                << "' is stale: the .proto comments changed. Regenerate it with "
                << "`cmake --build <build dir> --target docs-config` and commit it.\n";
      return 1;
    }
    std::cout << o.check_path << " is up to date\n";
    return 0;
  }
  std::ofstream out(o.out_path, std::ios::binary | std::ios::trunc);
  if (!out || !(out << text) || !(out.flush())) {
    std::cerr << "navsafe-config-doc: cannot write '" << o.out_path << "'\n";
    return 2;
  }
  return 0;
}
