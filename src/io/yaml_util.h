// Internal YAML helpers of the io layer: every lookup names the file, the key path and its line
// in the InputError it throws.
#pragma once

#include <yaml-cpp/yaml.h>

#include <initializer_list>
#include <optional>
#include <string>
#include <vector>

#include "optikin/core/error.h"

namespace optikin::io::internal {

struct YamlCtx {
  std::string file;
};

// Runs a reader over a parsed YAML tree: a yaml-cpp exception escaping it (a lookup the reader
// did not guard, such as a map where it expected a scalar) becomes an InputError naming the file
// and the line, never a crash or an "internal error".
template <typename F>
auto GuardYaml(const std::string& file, F&& read) -> decltype(read()) {
  try {
    return read();
  } catch (const YAML::Exception& e) {
    throw InputError(file, e.mark.is_null() ? "" : "line " + std::to_string(e.mark.line + 1),
                     "unexpected YAML structure: " + e.msg);
  }
}

// Parses YAML text whose top level must be a map. Accepts OpenCV's `%YAML:1.0` directive.
YAML::Node LoadYaml(const std::string& text, const std::string& file);

// `key (line N)` when the node knows its line, else `key`.
std::string At(const std::string& key, const YAML::Node& node);

// The first of `keys` present (and not null) in `map`; sets *found to its name.
std::optional<YAML::Node> FindKey(const YAML::Node& map, std::initializer_list<const char*> keys,
                                  std::string* found);

// Like FindKey, but throws "missing key" naming `parent` (or the first key) when none is there.
// *found receives `parent.key`.
YAML::Node Require(const YamlCtx& ctx, const YAML::Node& map, const std::string& parent,
                   std::initializer_list<const char*> keys, std::string* found = nullptr);

double AsDouble(const YamlCtx& ctx, const YAML::Node& n, const std::string& key);
int AsPositiveInt(const YamlCtx& ctx, const YAML::Node& n, const std::string& key);
int AsInt(const YamlCtx& ctx, const YAML::Node& n, const std::string& key, int lo, int hi);
std::string AsString(const YamlCtx& ctx, const YAML::Node& n, const std::string& key);
std::vector<double> AsDoubleList(const YamlCtx& ctx, const YAML::Node& n, const std::string& key);
std::vector<double> AsDoubleListOfSize(const YamlCtx& ctx, const YAML::Node& n,
                                       const std::string& key, std::size_t size,
                                       const std::string& what);

}  // namespace optikin::io::internal
