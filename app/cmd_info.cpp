// stun info: describe a structure .mat, a run file, a .npy array, a model,
// a pickle, an image or a dataset folder.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>

#include "app/commands.h"
#include "app/info_full.h"
#include "core/io/folder_layout.h"
#include "core/io/msls.h"
#include "core/io/npy.h"
#include "core/io/run_file.h"
#include "core/io/structure_file.h"
#include "core/torchio/numpy_pickle.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/json_text.h"
#include "core/util/text.h"

#include <nlohmann/json.hpp>

namespace stun::cli {
namespace fs = std::filesystem;
namespace {

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

void print_extent(const char* label, const MatrixD& utm) {
  if (utm.rows == 0) return;
  double e0 = utm(0, 0), e1 = e0, n0 = utm(0, 1), n1 = n0;
  for (int64_t i = 0; i < utm.rows; ++i) {
    e0 = std::min(e0, utm(i, 0)), e1 = std::max(e1, utm(i, 0));
    n0 = std::min(n0, utm(i, 1)), n1 = std::max(n1, utm(i, 1));
  }
  std::cout << "  " << label << " extent: easting " << fmt("%.1f", e0) << " .. " << fmt("%.1f", e1)
            << ", northing " << fmt("%.1f", n0) << " .. " << fmt("%.1f", n1) << " ("
            << fmt("%.0f", e1 - e0) << " x " << fmt("%.0f", n1 - n0) << " m)\n";
}

// "night: number, 0 .. 1, mean 0.12" or "view_direction: Forward 812, Sideways 97".
std::string describe_attribute(const Attribute& a) {
  std::string out = "    " + shown(a.name) + ": ";
  if (a.is_text()) {
    const auto levels = a.levels();
    if (levels.size() > 12)
      return out + "text, " + std::to_string(levels.size()) + " distinct values";
    std::map<std::string, int64_t> count;
    for (const auto& l : a.labels) ++count[l];
    for (size_t i = 0; i < levels.size(); ++i) {
      out += (i ? ", " : "") + (levels[i].empty() ? "(empty)" : shown(levels[i])) + " " +
             std::to_string(count[levels[i]]);
    }
    return out;
  }
  double lo = 0, hi = 0, sum = 0;
  int64_t n = 0;
  for (double v : a.numbers) {
    if (!std::isfinite(v)) continue;
    lo = n ? std::min(lo, v) : v;
    hi = n ? std::max(hi, v) : v;
    sum += v;
    ++n;
  }
  out += "number";
  if (n > 0)
    out += ", " + fmt("%.4g", lo) + " .. " + fmt("%.4g", hi) + ", mean " +
           fmt("%.4g", sum / double(n));
  if (n < int64_t(a.numbers.size()))
    out += ", " + std::to_string(int64_t(a.numbers.size()) - n) + " unknown";
  return out;
}

void print_attributes(const char* label, const std::vector<Attribute>& list) {
  if (list.empty()) return;
  std::cout << "  " << label << " attributes: " << list.size() << "\n";
  for (const Attribute& a : list) std::cout << describe_attribute(a) << "\n";
}

void print_dataset(const PlaceDataset& d) {
  std::cout << "  name: " << shown(d.name) << "\n  split: " << shown(d.split)
            << "\n  database images: " << d.num_db() << "\n  queries: " << d.num_queries() << "\n";
  if (!d.db_root.empty()) std::cout << "  database root: " << shown(d.db_root) << "\n";
  if (!d.q_root.empty()) std::cout << "  query root: " << shown(d.q_root) << "\n";
  std::cout << "  posDistThr: " << d.pos_dist_thr << " m, posDistSqThr: " << d.pos_dist_sq_thr
            << ", nonTrivPosDistSqThr: " << d.non_triv_pos_dist_sq_thr
            << " (STUN evaluation radius " << fmt("%.3g", d.stun_radius()) << " m)\n";
  print_extent("database", d.utm_db);
  print_extent("query", d.utm_q);
  if (!d.db_images.empty() && !d.db_images.front().empty())
    std::cout << "  first database image: " << shown(d.db_images.front()) << "\n";
  if (!d.q_images.empty() && !d.q_images.front().empty())
    std::cout << "  first query image: " << shown(d.q_images.front()) << "\n";
  print_attributes("query", d.q_attributes);
  print_attributes("database", d.db_attributes);
}

// An MSLS root or city folder: its cities, and each train_val city read as
// `stun embed` reads it. Returns false when a city could not be read.
bool info_msls(const fs::path& p, const MslsOptions& opt) {
  const MslsLayout layout = scan_msls(p);
  std::cout << shown(p.string()) << ": MSLS " << (layout.single_city ? "city folder" : "folder")
            << "\n";
  auto list = [](const std::vector<std::string>& v) {
    std::string s;
    for (const auto& c : v) s += (s.empty() ? "" : ", ") + shown(c);
    return s.empty() ? std::string("none") : s;
  };
  if (!layout.single_city) {
    std::cout << "  train_val cities (" << layout.train_val.size()
              << "): " << list(layout.train_val) << "\n  test cities (" << layout.test.size()
              << ", no positions: scored by the "
              << "MSLS server): " << list(layout.test) << "\n";
  }
  std::cout << "  positives within " << fmt("%.3g", kMslsRadius) << " m; panoramas "
            << (opt.keep_panoramas ? "kept" : "left out") << "\n";
  bool ok = true;
  for (const auto& c : opt.cities.empty() ? layout.train_val : opt.cities) {
    try {
      const MslsCity city = read_msls_city(layout, c, opt);
      std::cout << "city " << shown(c) << ": " << city.data.num_db() << " database images, "
                << city.data.num_queries() << " queries (" << city.db_panoramas << " + "
                << city.q_panoramas << " panoramas " << (opt.keep_panoramas ? "kept" : "left out")
                << (city.has_sequences ? "" : "; no seq_info.csv") << ")\n";
      print_extent("database", city.data.utm_db);
      print_extent("query", city.data.utm_q);
      print_attributes("query", city.data.q_attributes);
    } catch (const StunError& e) {
      std::cerr << "city " << shown(c) << ": " << shown(e.what()) << "\n";
      ok = false;
    }
  }
  return ok;
}

bool starts_with_bytes(const fs::path& p, const std::string& magic) {
  std::ifstream in(p, std::ios::binary);
  std::string buf(magic.size(), '\0');
  in.read(buf.data(), std::streamsize(buf.size()));
  return in.gcount() == std::streamsize(magic.size()) && buf == magic;
}

void info_run(const fs::path& p) {
  RunReadOptions ro;
  ro.load_descriptors = false;
  RunFile run = read_run_file(p, ro);
  std::cout << shown(p.string()) << ": STUN run file (created " << shown(run.created) << " by "
            << shown(run.tool) << ")\n";
  print_dataset(run.dataset);
  int64_t with_pos = 0;
  for (int64_t q = 0; q < run.positives.num_queries(); ++q) with_pos += run.positives.count(q) > 0;
  std::cout << "  positives at " << fmt("%.3g", run.radius_m)
            << " m: " << run.positives.indices.size() << " pairs; " << with_pos << " of "
            << run.positives.num_queries() << " queries have at least one\n";
  std::cout << "  methods: " << run.methods.size() << "\n";
  for (const auto& m : run.methods) {
    std::cout << "    " << shown(m.name) << ": kind " << shown(m.kind) << ", D = " << m.dim
              << ", Ds = " << m.sigma_dim << ", K = " << m.retrieval.k();
    if (!m.backbone.empty()) std::cout << ", backbone " << shown(m.backbone);
    if (!m.loss.empty()) std::cout << ", loss " << shown(m.loss);
    if (m.input_size > 0) std::cout << ", input " << m.input_size << " px";
    std::cout << "\n";
  }
  for (const auto& t : run.training) {
    std::cout << "  training curves '" << shown(t.name) << "': ";
    for (size_t i = 0; i < t.series.size(); ++i) {
      std::cout << (i ? ", " : "") << shown(t.series[i].first) << " (" << t.series[i].second.size()
                << ")";
    }
    std::cout << "\n";
  }
}

void info_npy(const fs::path& p) {
  NpyHeader h = read_npy_header(p);
  std::cout << shown(p.string()) << ": NumPy array, dtype " << shown(h.descr) << ", shape (";
  for (size_t i = 0; i < h.shape.size(); ++i) std::cout << (i ? ", " : "") << h.shape[i];
  std::cout << (h.shape.size() == 1 ? ",)" : ")") << (h.fortran_order ? ", Fortran order" : "")
            << "\n";
  if (h.descr.size() >= 2 && (h.descr[1] == 'f') && h.shape.size() <= 2) {
    MatrixD m = read_npy_f64(p);
    double lo = 0, hi = 0, sum = 0;
    bool first = true;
    int64_t nonfinite = 0;
    for (double v : m.data) {
      if (!std::isfinite(v)) {
        ++nonfinite;
        continue;
      }
      lo = first ? v : std::min(lo, v), hi = first ? v : std::max(hi, v), sum += v, first = false;
    }
    const double n = double(m.data.size() - size_t(nonfinite));
    std::cout << "  min " << lo << ", max " << hi << ", mean " << (n > 0 ? sum / n : 0.0);
    if (nonfinite) std::cout << ", " << nonfinite << " NaN/inf values";
    std::cout << "\n";
  }
}

// A synthetic city folder: its manifest, then each split's structure file.
void info_synth(const fs::path& dir) {
  nlohmann::ordered_json m;
  try {
    m = nlohmann::ordered_json::parse(read_text_file(dir / "manifest.json"));
  } catch (const nlohmann::json::exception& e) {
    throw StunError((dir / "manifest.json").string() + ": not valid JSON: " + e.what());
  }
  std::cout << shown(dir.string()) << ": synthetic city dataset ("
            << shown(m.value("generator", "?")) << ", preset " << shown(m.value("preset", "?"))
            << ", seed " << m.value("seed", 0) << ")\n";
  if (m.contains("image_size") && m["image_size"].size() == 2) {
    std::cout << "  images: " << json_text(m["image_size"][0], -1, true) << " x "
              << json_text(m["image_size"][1], -1, true) << " px, " << m.value("yaws", 0)
              << " yaws x " << m.value("pitches", 0)
              << " pitches per database place, horizontal field of view "
              << fmt("%.0f", m.value("hfov_deg", 0.0)) << " deg\n";
  }
  if (!m.contains("splits")) return;
  for (const auto& [name, s] : m["splits"].items()) {
    const int64_t nq = s.value("queries", int64_t(0));
    std::cout << "  " << shown(name) << ": " << s.value("database_images", int64_t(0))
              << " database, " << nq << " queries, " << s.value("limited_view_queries", int64_t(0))
              << " limited view ("
              << fmt("%.1f", 100.0 * double(s.value("limited_view_queries", int64_t(0))) /
                                 double(std::max<int64_t>(1, nq)))
              << "%), raw-pixel recall@1 " << fmt("%.3f", s.value("pixel_baseline_recall@1", 0.0))
              << ", structure " << shown(s.value("structure", std::string())) << "\n";
  }
  std::cout << "  database root: " << shown((dir / m.value("database_root", "database")).string())
            << "\n  query root: " << shown((dir / m.value("query_root", "queries")).string())
            << "\n  per-query nuisances: structure/<name>_<split>_queries.csv\n";
}

// A plain pickle of numpy arrays (a STUN result pickle, say): each object.
void info_pickle(const fs::path& p) {
  const std::vector<PickledObject> objs = read_pickle_stream(p, 64);
  static const char* const stun_names[] = {"mu_q",  "mu_db", "sigma_q",  "sigma_db", "preds",
                                           "dists", "gt",    "whole_mu", "whole_var"};
  const bool stun = objs.size() == 9;
  std::cout << shown(p.string()) << ": Python pickle, " << objs.size() << " object"
            << (objs.size() == 1 ? "" : "s")
            << (stun ? " (the layout of the released STUN evaluation's result pickle: 'stun "
                       "import stun-pickle FILE --data STRUCT.mat')"
                     : "")
            << "\n";
  for (size_t i = 0; i < objs.size(); ++i) {
    std::cout << "  " << i + 1 << (stun ? std::string(" ") + stun_names[i] : std::string()) << ": ";
    if (!objs[i].is_array) {
      std::cout << shown(objs[i].description) << "\n";
      continue;
    }
    const NumpyArray& a = objs[i].array;
    std::cout << "array " << shown(a.dtype) << " " << a.shape_text();
    if (a.is_object() && !a.objects.empty())
      std::cout << " of arrays (first: " << shown(a.objects.front().dtype) << " "
                << a.objects.front().shape_text() << ")";
    std::cout << "\n";
  }
}

// stun info's options, each field its default.
struct InfoArgs {
  std::string target;  // FILE_OR_FOLDER
  std::string split;   // empty: the folder is one split
  std::string cities;  // empty: every train_val city
  bool keep_panoramas = false;
};

int run_info(const InfoArgs& a) {
  const fs::path p = a.target;
  std::error_code ec;
  if (!fs::exists(p, ec)) throw StunError(p.string() + ": no such file or folder");
  if (fs::is_directory(p, ec) && fs::is_regular_file(p / "manifest.json", ec)) {
    info_synth(p);
    return 0;
  }
  if (is_msls_folder(p)) {
    MslsOptions mo;
    mo.cities = split_city_list(a.cities);
    mo.keep_panoramas = a.keep_panoramas;
    return info_msls(p, mo) ? 0 : 1;
  }
  if (fs::is_directory(p, ec)) {
    PlaceDataset d = read_folder_layout(p, a.split);
    std::cout << shown(p.string()) << ": dataset folder (@utm_east@utm_north@ file names)\n";
    print_dataset(d);
    return 0;
  }
  if (starts_with_bytes(p, "\xff\xd8\xff") || starts_with_bytes(p, "\x89PNG\r\n\x1a\n")) {
    info_image(p);
  } else if (starts_with_bytes(p, "\x93NUMPY")) {
    info_npy(p);
  } else if (is_run_file(p)) {
    info_run(p);
  } else if (p.extension() == ".mat" || starts_with_bytes(p, "MATLAB")) {
    PlaceDataset d = read_structure_file(p);
    std::cout << shown(p.string()) << ": NetVLAD structure file (dbStruct)\n";
    print_dataset(d);
  } else if (looks_like_pickle(p)) {
    info_pickle(p);
  } else if (starts_with_bytes(p, "PK\x03\x04")) {
    info_model(p);  // zip archives: torch::save, torch.save and torch.jit.save files
  } else if (starts_with_bytes(p, "\x89HDF\r\n\x1a\n")) {
    // An HDF5 file that is not a run file: let the reader say what is wrong.
    info_run(p);
  } else {
    throw StunError(
        p.string() +
        ": not a file stun knows (expected a .mat structure file, a run file, a .npy or a model)");
  }
  return 0;
}

}  // namespace

Run define_info(CLI::App& cmd) {
  describe(cmd,
           "Describes a NetVLAD structure file (.mat, v5 or v7.3), a STUN run file (.h5), a NumPy\n"
           ".npy array, a model (this project's checkpoint, a torch.save file, TorchScript), a\n"
           "pickle of numpy arrays (the released STUN evaluation's results), a JPEG or PNG image\n"
           "(decoded whole), a synthetic city folder (its manifest and splits), an MSLS folder\n"
           "(the root holding train_val/, or one city), or a dataset folder in the\n"
           "@utm_east@utm_north@ layout.");
  auto a = std::make_shared<InfoArgs>();
  using Doc = OptionDoc;
  CliOptions o(cmd);
  o.positional("FILE_OR_FOLDER", a->target, "the file or folder to describe");
  o.text(Doc("split", "NAME", "split to read from a folder-layout dataset (train, val, test)"),
         a->split);
  o.text(Doc("cities", "LIST", "MSLS: the cities to read (default: every train_val city)"),
         a->cities);
  o.flag(Doc("keep-panoramas", "", "MSLS: count the panoramas in, as stun embed --keep-panoramas"),
         a->keep_panoramas);
  return [a] { return run_info(*a); };
}

}  // namespace stun::cli
