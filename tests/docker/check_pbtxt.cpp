// navsafe-check-pbtxt: parses text-format config files against a message
// type of a FileDescriptorSet (protoc --descriptor_set_out --include_imports),
// so that configs shipped outside the C++ loaders' tests (docker/configs/)
// are checked against the real schema.
//
//   navsafe-check-pbtxt SET MESSAGE FILE...
//
// For each FILE: exit status 1 with "FILE:line:col: message" on a syntax
// error or an unknown field. On success prints one line per string field
// whose name ends in _config, _dir, _file or _yaml, set anywhere in the
// message tree: "FILE\tfield.path\tvalue" (the caller resolves these paths).
// Exit status 2: bad command line or unreadable input. Single-threaded.
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>
#include <google/protobuf/dynamic_message.h>
#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

namespace {

namespace pb = google::protobuf;

class Collector : public pb::io::ErrorCollector {
 public:
  explicit Collector(std::string file) : file_(std::move(file)) {}
  void AddError(int line, pb::io::ColumnNumber column, const std::string& message) override {
    std::cerr << file_ << ":" << line + 1 << ":" << column + 1 << ": " << message << "\n";
    ++errors_;
  }
  void AddWarning(int line, pb::io::ColumnNumber column, const std::string& message) override {
    std::cerr << file_ << ":" << line + 1 << ":" << column + 1 << ": warning: " << message << "\n";
  }
  int errors() const { return errors_; }

 private:
  std::string file_;
  int errors_ = 0;
};

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

bool IsPathField(const pb::FieldDescriptor* f) {
  if (f->cpp_type() != pb::FieldDescriptor::CPPTYPE_STRING) return false;
  const std::string& n = f->name();
  return EndsWith(n, "_config") || EndsWith(n, "_dir") || EndsWith(n, "_file") ||
         EndsWith(n, "_yaml");
}

void ListPaths(const std::string& file, const std::string& prefix, const pb::Message& m) {
  const pb::Reflection* r = m.GetReflection();
  std::vector<const pb::FieldDescriptor*> fields;
  r->ListFields(m, &fields);
  for (const pb::FieldDescriptor* f : fields) {
    const std::string path = prefix.empty() ? f->name() : prefix + "." + f->name();
    if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
      if (f->is_repeated()) {
        for (int i = 0; i < r->FieldSize(m, f); ++i) {
          ListPaths(file, path, r->GetRepeatedMessage(m, f, i));
        }
      } else {
        ListPaths(file, path, r->GetMessage(m, f));
      }
    } else if (IsPathField(f)) {
      if (f->is_repeated()) {
        for (int i = 0; i < r->FieldSize(m, f); ++i) {
          std::cout << file << "\t" << path << "\t" << r->GetRepeatedString(m, f, i) << "\n";
        }
      } else {
        std::cout << file << "\t" << path << "\t" << r->GetString(m, f) << "\n";
      }
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4) {
    std::cerr << "usage: navsafe-check-pbtxt SET MESSAGE FILE...\n";
    return 2;
  }
  std::ifstream in(argv[1], std::ios::binary);
  std::ostringstream raw;
  raw << in.rdbuf();
  pb::FileDescriptorSet set;
  if (!in || !set.ParseFromString(raw.str())) {
    std::cerr << "navsafe-check-pbtxt: cannot read descriptor set '" << argv[1] << "'\n";
    return 2;
  }
  pb::DescriptorPool pool;
  for (const auto& fdp : set.file()) {
    if (pool.BuildFile(fdp) == nullptr) {
      std::cerr << "navsafe-check-pbtxt: cannot build '" << fdp.name() << "'\n";
      return 2;
    }
  }
  const pb::Descriptor* type = pool.FindMessageTypeByName(argv[2]);
  if (type == nullptr) {
    std::cerr << "navsafe-check-pbtxt: no message '" << argv[2] << "' in the descriptor set\n";
    return 2;
  }
  pb::DynamicMessageFactory factory(&pool);
  int bad = 0;
  for (int i = 3; i < argc; ++i) {
    const std::string file = argv[i];
    std::ifstream f(file);
    if (!f) {
      std::cerr << file << ": cannot be read\n";
      ++bad;
      continue;
    }
    std::ostringstream text;
    text << f.rdbuf();
    std::unique_ptr<pb::Message> msg(factory.GetPrototype(type)->New());
    Collector errors(file);
    pb::TextFormat::Parser parser;
    parser.RecordErrorsTo(&errors);
    if (!parser.ParseFromString(text.str(), msg.get()) || errors.errors() > 0) {
      std::cerr << file << ": not a valid text-format " << type->full_name() << "\n";
      ++bad;
      continue;
    }
    ListPaths(file, "", *msg);
  }
  return bad == 0 ? 0 : 1;
}
