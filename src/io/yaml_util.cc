#include "yaml_util.h"

#include <cmath>

#include "optikin/core/error.h"
#include "text.h"

namespace optikin::io::internal {

std::string At(const std::string& key, const YAML::Node& node) {
  const YAML::Mark m = node.Mark();
  if (m.line >= 0) return key + " (line " + std::to_string(m.line + 1) + ")";
  return key;
}

// The first of `keys` present (and not null) in `map`; sets *found to its name.
std::optional<YAML::Node> FindKey(const YAML::Node& map, std::initializer_list<const char*> keys,
                                  std::string* found) {
  if (!map.IsMap()) return std::nullopt;
  for (const char* k : keys) {
    const YAML::Node n = map[k];
    if (n.IsDefined() && !n.IsNull()) {
      if (found) *found = k;
      return n;
    }
  }
  return std::nullopt;
}

namespace {
std::string KeyList(std::initializer_list<const char*> keys) {
  std::string s;
  for (const char* k : keys) s += std::string(s.empty() ? "" : " or ") + "`" + k + "`";
  return s;
}
}  // namespace

YAML::Node Require(const YamlCtx& ctx, const YAML::Node& map, const std::string& parent,
                   std::initializer_list<const char*> keys, std::string* found) {
  std::string name;
  const std::optional<YAML::Node> n = FindKey(map, keys, &name);
  if (!n) {
    throw InputError(ctx.file, parent.empty() ? std::string(*keys.begin()) : parent,
                     "missing key " + KeyList(keys));
  }
  if (found) *found = parent.empty() ? name : parent + "." + name;
  return *n;
}

double AsDouble(const YamlCtx& ctx, const YAML::Node& n, const std::string& key) {
  double v = 0;
  if (!n.IsScalar() || !ParseFiniteDouble(n.Scalar(), &v)) {
    throw InputError(ctx.file, At(key, n),
                     "expected a finite number, got " +
                         (n.IsScalar() ? "'" + n.Scalar() + "'" : std::string("a non-scalar")));
  }
  return v;
}

int AsPositiveInt(const YamlCtx& ctx, const YAML::Node& n, const std::string& key) {
  const double v = AsDouble(ctx, n, key);
  if (!(v >= 1 && v <= 1e6 && v == std::floor(v)))
    throw InputError(ctx.file, At(key, n),
                     "expected a positive whole number, got '" + n.Scalar() + "'");
  return int(v);
}

std::vector<double> AsDoubleList(const YamlCtx& ctx, const YAML::Node& n, const std::string& key) {
  if (!n.IsSequence()) throw InputError(ctx.file, At(key, n), "expected a list of numbers");
  std::vector<double> out;
  for (std::size_t i = 0; i < n.size(); ++i)
    out.push_back(AsDouble(ctx, n[i], key + "[" + std::to_string(i) + "]"));
  return out;
}

std::vector<double> AsDoubleListOfSize(const YamlCtx& ctx, const YAML::Node& n,
                                       const std::string& key, std::size_t size,
                                       const std::string& what) {
  std::vector<double> v = AsDoubleList(ctx, n, key);
  if (v.size() != size)
    throw InputError(ctx.file, At(key, n),
                     "expected " + std::to_string(size) + " values (" + what + "), got " +
                         std::to_string(v.size()));
  return v;
}

YAML::Node LoadYaml(const std::string& text, const std::string& file) {
  // OpenCV writes the directive as `%YAML:1.0`, which is not YAML; blank that line (keeping line
  // numbers) and let yaml-cpp read the rest.
  std::string t = text;
  if (t.rfind("%YAML", 0) == 0) {
    const std::size_t eol = t.find('\n');
    t.replace(0, eol == std::string::npos ? t.size() : eol, "");
  }
  try {
    YAML::Node root = YAML::Load(t);
    if (!root.IsMap()) throw InputError(file, "", "expected a YAML map at the top level");
    return root;
  } catch (const YAML::Exception& e) {
    throw InputError(file, "line " + std::to_string(e.mark.line + 1), "not valid YAML: " + e.msg);
  }
}

int AsInt(const YamlCtx& ctx, const YAML::Node& n, const std::string& key, int lo, int hi) {
  const double v = AsDouble(ctx, n, key);
  if (!(v >= lo && v <= hi && v == std::floor(v)))
    throw InputError(ctx.file, At(key, n),
                     "expected a whole number from " + std::to_string(lo) + " to " +
                         std::to_string(hi) + ", got '" + n.Scalar() + "'");
  return int(v);
}

std::string AsString(const YamlCtx& ctx, const YAML::Node& n, const std::string& key) {
  if (!n.IsScalar()) throw InputError(ctx.file, At(key, n), "expected a name (a string)");
  return n.Scalar();
}

}  // namespace optikin::io::internal
