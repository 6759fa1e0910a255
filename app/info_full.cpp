// stun info of a model file or an image, in stun-full (app/info_full.h).

#include <fstream>
#include <iostream>
#include <optional>

#include <nlohmann/json.hpp>

#include "app/info_full.h"
#include "core/eval/histogram_spread.h"  // read_image
#include "core/train/model_file.h"
#include "core/util/json_text.h"
#include "core/util/text.h"

namespace stun::cli {
namespace fs = std::filesystem;
namespace {

bool img_is_jpeg(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  char b[2] = {0, 0};
  in.read(b, 2);
  return b[0] == '\xff' && b[1] == '\xd8';
}

}  // namespace

void info_model(const fs::path& p) {
  const LoadedModel m = load_model(p);
  std::cout << shown(p.string()) << ": " << shown(m.info.source) << " model\n";
  std::cout << "  network     "
            << (m.net ? to_string(m.info.net.arch) +
                            (m.info.net.has_variance ? " student" : " teacher")
                      : std::string("TorchScript module"))
            << "\n  kind        " << shown(m.info.kind) << "\n  D / Ds      " << m.info.dim << " / "
            << m.info.sigma_dim << "\n  input       " << m.info.input_size << " px"
            << (m.info.source == "stun-checkpoint" ? "" : " (not recorded in the file: default)")
            << "\n";
  if (!m.info.loss.empty()) std::cout << "  loss        " << shown(m.info.loss) << "\n";
  // The sidecar's other entries are described, never trusted to have a type.
  const auto& side = m.info.sidecar;
  auto integer = [](const nlohmann::ordered_json& o, const char* key) -> std::optional<int64_t> {
    if (!o.is_object() || !o.contains(key) || !o.at(key).is_number_integer()) return std::nullopt;
    return o.at(key).get<int64_t>();
  };
  if (side.contains("preset")) {
    const auto& preset = side.at("preset");
    std::cout << "  preset      "
              << (preset.is_object() && preset.contains("name") && preset.at("name").is_string()
                      ? shown(preset.at("name").get<std::string>())
                      : json_text(preset, -1, true))
              << "\n";
  }
  if (const auto epoch = integer(side, "epoch")) {
    std::cout << "  epoch       " << *epoch + 1;
    if (side.contains("partial"))
      if (const auto partial = integer(side.at("partial"), "epoch"))
        std::cout << " finished; interrupted in epoch " << *partial + 1 << " (resumable)";
    std::cout << "\n";
  }
  if (side.contains("metrics"))
    std::cout << "  metrics     " << json_text(side.at("metrics"), -1, true) << "\n";
  if (side.contains("curves") && side.at("curves").is_object() &&
      side.at("curves").contains("epoch") && side.at("curves").at("epoch").is_array())
    std::cout << "  curves      " << side.at("curves").at("epoch").size() << " epochs\n";
}

void info_image(const fs::path& p) {
  const cv::Mat img = read_image(p);  // decodes it whole: a damaged image says so here
  std::cout << shown(p.string()) << ": " << (img_is_jpeg(p) ? "JPEG" : "PNG") << " image, "
            << img.cols << " x " << img.rows << " px, " << img.channels() << " channel"
            << (img.channels() == 1 ? "" : "s") << "\n";
}

}  // namespace stun::cli
