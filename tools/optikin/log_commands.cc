// `optikin log info BAG` and `optikin log import BAG --out LOG` (docs/log-format.md, "Bags").
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "commands.h"
#include "optikin/bag/bag.h"
#include "optikin/bag/bag_log.h"

namespace optikin::tools {
namespace {

struct LogArgs {
  std::string bag, out;
  BagArgs options;
  bool force = false;
};

void RunInfo(const LogArgs& a) {
  if (!bag::IsBag(a.bag))
    throw UsageError(a.bag + ": not a bag (.bag, .mcap, .db3 or a rosbag2 folder)");
  std::fputs(bag::BagInfo(a.bag).c_str(), stdout);
}

void RunImport(const LogArgs& a) {
  if (!bag::IsBag(a.bag))
    throw UsageError(a.bag + ": not a bag (.bag, .mcap, .db3 or a rosbag2 folder)");
  if (!a.force && std::filesystem::exists(a.out))
    throw UsageError(a.out + ": exists; choose another --out or pass --force");
  const io::Log log = ReadLogWarning(a.bag, a.options);
  std::vector<std::string> warnings;
  const std::size_t n = bag::ImportBag(log, a.out, &warnings);
  for (const std::string& w : warnings) std::fprintf(stderr, "optikin: warning: %s\n", w.c_str());
  std::printf("wrote %s: %zu frames%s%s\n", a.out.c_str(), n,
              log.reference ? ", reference/data.csv" : "",
              log.camera_text.empty() ? "" : ", camera.yaml");
}

}  // namespace

void RegisterLogCommands(CLI::App& app) {
  CLI::App* log = app.add_subcommand("log", "Bags (ROS 1, MCAP, rosbag2 sqlite3): list, import");
  log->require_subcommand(1);
  auto a = std::make_shared<LogArgs>();
  CLI::App* info = log->add_subcommand(
      "info", "A bag's format, duration and topics (type, count, rate), like `ros2 bag info`");
  info->add_option("bag", a->bag, "The bag: .bag, .mcap, .db3 or a rosbag2 folder")->required();
  info->callback([a] { RunInfo(*a); });
  CLI::App* import = log->add_subcommand(
      "import", "A bag written out as a log folder (cam0/, reference/, camera.yaml)");
  import->add_option("bag", a->bag, "The bag: .bag, .mcap, .db3 or a rosbag2 folder")->required();
  import->add_option("--out", a->out, "The log folder to write")->required();
  import->add_flag("--force", a->force, "Write into --out even if it exists");
  AddBagOptions(import, &a->options);
  import->callback([a] { RunImport(*a);
});
}  // namespace optikin::tools

}  // namespace optikin::tools
