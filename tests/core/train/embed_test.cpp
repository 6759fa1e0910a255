// Models in use: checkpoints round-trip with their sidecar, a file's
// architecture is recognised (and a wrong one named), embedding a dataset
// gives unit descriptors and positive variances, and `stun embed` writes a
// run file that `stun eval` reads.

#include <QProcess>
#include <QTemporaryDir>
#include <QtTest>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/eval/histogram_spread.h"
#include "core/eval/knn.h"
#include "core/io/run_file.h"
#include "core/io/structure_file.h"
#include "core/jobs/evaluate_run.h"
#include "core/model/device.h"
#include "core/model/preprocess.h"
#include "core/retrieval/pooled_run.h"
#include "core/train/embed.h"
#include "core/train/model_file.h"
#include "core/train/worker_threads.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "tests/support/expect_error.h"
#include "tests/support/tiny_city.h"

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

using namespace stun;
namespace fs = std::filesystem;

class EmbedTest : public QObject {
  Q_OBJECT
  QTemporaryDir dir_;
  fs::path root_;

  PlaceNet small_net(bool variance) {
    torch::manual_seed(5);
    PlaceNetOptions o;
    o.arch = BackboneArch::kSmall;
    o.has_variance = variance;
    return PlaceNet(o);
  }

 private Q_SLOTS:
  void initTestCase() {
    root_ = dir_.path().toStdString();
    testing::make_tiny_city(root_ / "city", 40, 20, 1);
  }

  void checkpointRoundTrip() {
    PlaceNet net = small_net(true);
    ModelInfo info;
    info.net = net->options();
    info.input_size = 64;
    info.kind = "stun";
    info.loss = "triplet";
    const fs::path file = root_ / "student.pt";
    save_model(net, info, file, {{"epoch", 3}});
    QVERIFY(fs::exists(sidecar_path(file)));
    LoadedModel back = load_model(file);
    QCOMPARE(back.info.input_size, 64);
    QCOMPARE(back.info.kind, std::string("stun"));
    QCOMPARE(back.info.loss, std::string("triplet"));
    QVERIFY(back.info.net.has_variance);
    QCOMPARE(back.info.sidecar["epoch"].get<int>(), 3);
    net->eval();
    back.net->eval();
    c10::InferenceMode guard;
    const torch::Tensor x = torch::randn({2, 3, 64, 64});
    const PlaceOutput a = net->forward(x), b = back.net->forward(x);
    QVERIFY(torch::equal(a.mu, b.mu));
    QVERIFY(torch::equal(a.s, b.s));
    // Frozen BatchNorm affine parameters stay frozen after loading.
    for (const auto& p : back.net->named_parameters()) {
      if (p.key().find(".bn") != std::string::npos || p.key() == "backbone.1.weight") {
        QVERIFY2(!p.value().requires_grad(), p.key().c_str());
      }
    }
  }

  // A sidecar's claims are checked before a network or a batch is built
  // from them: each bad value is named with the sidecar.
  void sidecarValuesAreChecked() {
    PlaceNet net = small_net(true);
    ModelInfo info;
    info.net = net->options();
    info.input_size = 64;
    info.kind = "stun";
    const fs::path file = root_ / "checked.pt";
    save_model(net, info, file);
    const fs::path side = sidecar_path(file);
    const nlohmann::ordered_json good = nlohmann::ordered_json::parse(read_text_file(side));
    QCOMPARE(good.at("embedding_dim").get<int64_t>(), net->dim());
    const std::vector<std::pair<std::string, nlohmann::ordered_json>> bad = {
        {"embedding_dim", 1000000000},
        {"embedding_dim", -1},
        {"embedding_dim", "256"},
        {"input_size", 100000},
        {"input_size", 0},
        {"input_size", "64"},
        {"format", "nope"},
        {"version", 99},
        {"kind", "magic"},
        {"variance_dim", -3}};
    for (const auto& [key, value] : bad) {
      nlohmann::ordered_json j = good;
      j[key] = value;
      write_text_atomically(side, j.dump());
      try {
        load_model(file);
        QFAIL(qPrintable(QString::fromStdString("no error for " + key + " = " + value.dump())));
      } catch (const StunError& e) {
        const std::string m = e.what();
        QVERIFY2(m.find(side.string()) != std::string::npos && m.find(key) != std::string::npos,
                 e.what());
      }
    }
    write_text_atomically(side, good.dump());
    QCOMPARE(load_model(file).info.input_size, 64);
  }

  // A JPEG whose header declares 65500 x 65500 pixels: OpenCV's assertion
  // becomes an error naming the file.
  void hugeJpegHeaderIsNamed() {
    const fs::path file = root_ / "huge.jpg";
    QVERIFY(cv::imwrite(file.string(), cv::Mat(8, 8, CV_8UC3, cv::Scalar(40, 90, 160))));
    std::string bytes = read_text_file(file);
    const size_t sof = bytes.find("\xFF\xC0");
    QVERIFY(sof != std::string::npos);
    // SOF0: marker, length (2), precision (1), height (2), width (2).
    for (size_t at : {sof + 5, sof + 7}) {
      bytes[at] = char(0xFF);
      bytes[at + 1] = char(0xDC);
    }
    write_text_atomically(file, bytes);
    try {
      read_image(file);
      QFAIL("no error for a 65500 x 65500 JPEG header");
    } catch (const StunError& e) {
      QVERIFY2(std::string(e.what()).find(file.string()) != std::string::npos, e.what());
    }
  }

  void wrongArchitectureNamesTheKey() {
    PlaceNet net = small_net(false);
    PlaceNetOptions o;
    o.arch = BackboneArch::kResNet18;
    PlaceNet other(o);
    std::vector<std::pair<std::string, torch::Tensor>> state;
    for (const auto& p : other->named_parameters()) state.emplace_back(p.key(), p.value());
    for (const auto& b : other->named_buffers()) state.emplace_back(b.key(), b.value());
    try {
      assign_state(net, state, "r18.pth");
      QFAIL("a resnet18 state was accepted by the small net");
    } catch (const StunError& e) {
      const QString m = e.what();
      QVERIFY2(m.startsWith("r18.pth: key 'backbone."), qPrintable(m));
      QVERIFY2(m.contains("has shape [") && m.contains("expected ["), qPrintable(m));
    }
    QVERIFY_THROWS_EXCEPTION(StunError, load_model(root_ / "absent.pt"));
  }

  void embedsADataset() {
    PlaceNet net = small_net(true);
    PlaceDataset d = testing::tiny_city_split(root_ / "city", "test");
    EmbedOptions eo;
    eo.input_size = 64;
    eo.batch = 7;  // not a divisor: the last batch is short
    const Embeddings db = embed_images(net, d.db_root, d.db_images, eo, "database");
    const Embeddings q = embed_images(net, d.q_root, d.q_images, eo, "queries");
    QCOMPARE(db.mu.rows, d.num_db());
    QCOMPARE(q.mu.rows, d.num_queries());
    QCOMPARE(q.mu.cols, net->dim());
    QCOMPARE(q.sigma_sq.cols, net->dim());
    for (int64_t i = 0; i < q.mu.rows; ++i) {
      double s = 0;
      for (int64_t j = 0; j < q.mu.cols; ++j) s += double(q.mu(i, j)) * q.mu(i, j);
      QVERIFY(std::fabs(s - 1.0) < 1e-4);
    }
    for (float v : q.sigma_sq.data) QVERIFY(v > 0.0f && std::isfinite(v));
    // Batch size does not change the result.
    eo.batch = 32;
    const Embeddings q2 = embed_images(net, d.q_root, d.q_images, eo, "queries");
    for (size_t i = 0; i < q.mu.data.size(); ++i)
      QVERIFY(std::fabs(q.mu.data[i] - q2.mu.data[i]) < 1e-5);
  }

  // The trainers' decoded-image cache: the same embeddings as decoding every
  // time, each image decoded once, nothing kept beyond the budget, and a
  // damaged image still an error naming it (and not kept).
  void imageCacheGivesTheSameEmbeddings() {
    PlaceNet net = small_net(true);
    PlaceDataset d = testing::tiny_city_split(root_ / "city", "test");
    EmbedOptions eo;
    eo.input_size = 64;
    eo.batch = 7;
    const Embeddings plain = embed_images(net, d.db_root, d.db_images, eo, "db");
    eo.images = std::make_shared<ImageCache>();
    const Embeddings first = embed_images(net, d.db_root, d.db_images, eo, "db");
    const Embeddings second = embed_images(net, d.db_root, d.db_images, eo, "db");
    QVERIFY(first.mu.data == plain.mu.data && second.mu.data == plain.mu.data);
    QVERIFY(second.sigma_sq.data == plain.sigma_sq.data);
    QCOMPARE(eo.images->misses(), d.num_db());
    QCOMPARE(eo.images->hits(), d.num_db());
    QCOMPARE(eo.images->bytes(), d.num_db() * 64 * 64 * 3);
    // The training batches read the same cache.
    const std::vector<std::string> some(d.db_images.begin(), d.db_images.begin() + 3);
    const torch::Tensor cached = load_image_batch(d.db_root, some, eo);
    QCOMPARE(eo.images->hits(), d.num_db() + 3);
    EmbedOptions no_cache = eo;
    no_cache.images = nullptr;
    QVERIFY(torch::equal(cached, load_image_batch(d.db_root, some, no_cache)));

    // A budget smaller than one image keeps nothing; every call decodes.
    ImageCache tiny(100);
    int decoded = 0;
    auto decode = [&] {
      ++decoded;
      return cv::Mat(8, 8, CV_8UC3, cv::Scalar(1, 2, 3));
    };
    tiny.get("a", decode);
    tiny.get("a", decode);
    QCOMPARE(decoded, 2);
    QCOMPARE(tiny.bytes(), int64_t(0));
    ImageCache roomy(1000);
    roomy.get("a", decode);
    roomy.get("a", decode);
    QCOMPARE(decoded, 3);
    QCOMPARE(roomy.bytes(), int64_t(8 * 8 * 3));
    QVERIFY_THROWS_EXCEPTION(StunError, roomy.get("bad", []() -> cv::Mat {
      throw StunError("bad.jpg: cannot decode");
    }));
    QCOMPARE(roomy.bytes(), int64_t(8 * 8 * 3));

    // The preprocessing's two halves are the whole, to the bit.
    cv::Mat img(96, 128, CV_8UC3);
    cv::randu(img, 0, 255);
    QVERIFY(torch::equal(preprocess_image(img, 64), normalised_tensor(rgb_at_input_size(img, 64))));
    QVERIFY(
        torch::equal(preprocess_image(img, 160), normalised_tensor(rgb_at_input_size(img, 160))));

    // Damaged images are named with and without a cache, and not kept.
    const fs::path bad = root_ / "bad_cache";
    fs::create_directories(bad);
    { std::ofstream(bad / "x.jpg") << "not a jpeg"; }
    const int64_t kept = eo.images->bytes();
    try {
      embed_images(net, bad, {"x.jpg"}, eo, "db");
      QFAIL("damaged image accepted");
    } catch (const StunError& e) {
      QVERIFY2(QString(e.what()).contains("x.jpg"), e.what());
    }
    QCOMPARE(eo.images->bytes(), kept);
  }

  // The loaders' pool: results and exceptions come back through the
  // future; a task that waits for other tasks (a batch waiting for its
  // loaders) does not deadlock, because the pool grows; and sequential
  // batches reuse its threads instead of starting new ones, each of which
  // would re-create LibTorch's pthreadpool on its first operation.
  void workerThreadsAreReused() {
    WorkerThreads& pool = WorkerThreads::shared();
    QCOMPARE(pool.run([] { return 41 + 1; }).get(), 42);
    auto failing = pool.run([]() -> int { throw StunError("from the pool"); });
    EXPECT_STUN_ERROR(failing.get(), "from", "the pool");
    auto outer = pool.run([&pool] {
      auto a = pool.run([] { return 1; });
      auto b = pool.run([] { return 2; });
      return a.get() + b.get();
    });
    QCOMPARE(outer.get(), 3);
    const int before = pool.threads_started();
    for (int i = 0; i < 50; ++i) {
      auto t = pool.run([] { return torch::ones({64, 64}).sum().item<float>(); });
      QCOMPARE(t.get(), 4096.0f);
    }
    QCOMPARE(pool.threads_started(), before);
    // An embedding's loaders run there too: it starts no thread of its own
    // (the pool already has the two its loaders need: the outer task above
    // and one of its inner ones ran at once).
    PlaceNet net = small_net(false);
    const PlaceDataset d = testing::tiny_city_split(root_ / "city", "test");
    EmbedOptions eo;
    eo.input_size = 64;
    eo.loader_threads = 2;
    QVERIFY(before >= 2);
    for (int i = 0; i < 3; ++i)
      QCOMPARE(embed_images(net, d.q_root, d.q_images, eo, "queries").mu.rows, d.num_queries());
    QCOMPARE(pool.threads_started(), before);
  }

  void missingImageIsNamed() {
    PlaceNet net = small_net(false);
    EmbedOptions eo;
    eo.input_size = 64;
    try {
      embed_images(net, root_ / "city/database", {"test/000000_yaw01.jpg", "test/nope.jpg"}, eo,
                   "db");
      QFAIL("missing image accepted");
    } catch (const StunError& e) {
      QVERIFY2(QString(e.what()).contains("nope.jpg"), e.what());
    }
  }

  // One device for every model and batch: auto is the CPU on a machine
  // without CUDA, cuda there is refused with the reason, a loaded model and
  // its outputs live where they should.
  void deviceFollowsTheChoice() {
    QCOMPARE(set_device("cpu"), DeviceKind::kCpu);
    QCOMPARE(compute_device(), torch::Device(torch::kCPU));
    QCOMPARE(device_name(), std::string("cpu"));
    EXPECT_STUN_ERROR(set_device("gpu"), "--device", "expects auto, cpu or cuda, got 'gpu'");
    const torch::Tensor t = torch::ones({2, 3});
    QVERIFY(to_compute(t).is_same(t));  // on the CPU no copy is made
    QVERIFY(to_host(t).device().is_cpu());
    if (cuda_available()) {
      QCOMPARE(set_device("auto"), DeviceKind::kCuda);
      QVERIFY(to_compute(t).device().is_cuda());
      QVERIFY(to_host(to_compute(t)).equal(t));
      set_device("cpu");
    } else {
      QCOMPARE(set_device("auto"), DeviceKind::kCpu);
      EXPECT_STUN_ERROR(set_device("cuda"), "--device cuda", "this LibTorch sees no CUDA device");
      QCOMPARE(device_kind(), DeviceKind::kCpu);  // a refused choice changes nothing
    }
    // A saved model loads onto the compute device and embeds from there.
    PlaceNet net = small_net(true);
    ModelInfo info;
    info.net = net->options();
    info.input_size = 64;
    info.kind = "stun";
    save_model(net, info, root_ / "device.pt");
    const LoadedModel lm = load_model(root_ / "device.pt");
    for (const auto& p : lm.net->parameters()) QCOMPARE(p.device(), compute_device());
    const auto [mu, var] = Embedder(lm).run(torch::zeros({2, 3, 64, 64}));
    QVERIFY(mu.device().is_cpu() && var.device().is_cpu());
    QCOMPARE(mu.size(0), int64_t(2));
  }

  // The command as a user runs it.
  void embedCommandWritesARunFile() {
    PlaceNet teacher = small_net(false);
    ModelInfo info;
    info.net = teacher->options();
    info.input_size = 64;
    save_model(teacher, info, root_ / "teacher.pt");
    PlaceNet student = small_net(true);
    info.net = student->options();
    info.kind = "stun";
    save_model(student, info, root_ / "stun.pt");
    const QString out = QString::fromStdString((root_ / "run.h5").string());
    QProcess p;
    p.start(qEnvironmentVariable("STUN_BINARY"),
            {"embed", "--data",
             QString::fromStdString((root_ / "city/structure/synthcity_test.mat").string()),
             "--model", QString::fromStdString("teacher=" + (root_ / "teacher.pt").string()),
             "--model", QString::fromStdString("stun=" + (root_ / "stun.pt").string()), "--out",
             out, "--threads", "2", "--device", "cpu"});
    QVERIFY(p.waitForFinished(120000));
    QVERIFY2(p.exitCode() == 0, p.readAllStandardError().constData());
    const QString printed = p.readAllStandardOutput();
    QVERIFY(printed.contains("r@1/5/10"));
    const RunFile run = read_run_file(out.toStdString());
    QCOMPARE(run.methods.size(), size_t(2));
    QCOMPARE(run.methods[0].name, std::string("teacher"));
    QCOMPARE(run.methods[0].kind, std::string("teacher"));
    QCOMPARE(run.methods[0].sigma_dim, int64_t(0));
    QCOMPARE(run.methods[1].kind, std::string("stun"));
    QCOMPARE(run.methods[1].sigma_dim, run.methods[1].dim);
    QCOMPARE(run.methods[1].backbone, std::string("small"));
    QCOMPARE(run.methods[1].input_size, int64_t(64));
    QCOMPARE(run.radius_m, 10.0);
    // The synthetic city's per-query table rides along as query attributes.
    const Attribute* haze = find_attribute(run.dataset.q_attributes, "haze");
    QVERIFY(haze && !haze->is_text());
    QCOMPARE(int64_t(haze->numbers.size()), run.dataset.num_queries());
    QVERIFY(find_attribute(run.dataset.q_attributes, "limited_view"));
    QVERIFY(find_attribute(run.dataset.db_attributes, "heading_deg"));
    QVERIFY(printed.contains("Spearman's rho of each uncertainty with the query attributes"));
    // `stun info` of a model: the light stun hands it to stun-full, which loads it.
    p.start(qEnvironmentVariable("STUN_BINARY"),
            {"info", QString::fromStdString((root_ / "stun.pt").string())});
    QVERIFY(p.waitForFinished(60000));
    QVERIFY2(p.exitCode() == 0, p.readAllStandardError().constData());
    const QString described = p.readAllStandardOutput();
    QVERIFY2(described.contains("stun-checkpoint model") && described.contains("small student"),
             qPrintable(described));
    // A device this machine lacks is refused before any work, with the reason.
    if (!cuda_available()) {
      p.start(qEnvironmentVariable("STUN_BINARY"),
              {"embed", "--data",
               QString::fromStdString((root_ / "city/structure/synthcity_test.mat").string()),
               "--model", QString::fromStdString("stun=" + (root_ / "stun.pt").string()), "--out",
               out + ".cuda", "--device", "cuda"});
      QVERIFY(p.waitForFinished(60000));
      QCOMPARE(p.exitCode(), 1);
      const QString err = p.readAllStandardError();
      QVERIFY2(err.contains("--device cuda") && err.contains("--device cpu"), qPrintable(err));
      QVERIFY(!QFile::exists(out + ".cuda"));
    }
    // A bad model spec is a clear error.
    p.start(qEnvironmentVariable("STUN_BINARY"),
            {"embed", "--data",
             QString::fromStdString((root_ / "city/structure/synthcity_test.mat").string()),
             "--model", "broken", "--out", out + ".x"});
    QVERIFY(p.waitForFinished(60000));
    QVERIFY(p.exitCode() != 0);
    QVERIFY(QString(p.readAllStandardError()).contains("NAME=CKPT"));
    QVERIFY(!QFile::exists(out + ".x"));
  }

  // `stun embed`'s streaming: the database in blocks (7 rows, batches of 32
  // straddling them) goes to the file as it is embedded, and the file holds
  // exactly what the in-memory job gives, ranked exactly as kNN over the
  // whole database ranks. Nothing is at the target before the commit, and a
  // stop or a failing evaluation leaves no file. Uses the models of
  // embedCommandWritesARunFile.
  void streamedEmbeddingEqualsTheInMemoryOne() {
    const PlaceDataset d = testing::tiny_city_split(root_ / "city", "test");
    const std::vector<ModelSpec> models = {{"teacher", root_ / "teacher.pt", false},
                                           {"stun", root_ / "stun.pt", false}};
    EmbedRunOptions whole;
    const RunFile mem = embed_run(d, models, whole);
    EmbedRunOptions blocks;
    blocks.block_rows = 7;
    const fs::path dir = root_ / "streamed";
    fs::create_directories(dir);
    const fs::path out = dir / "run.h5";
    bool seen = false;
    const RunFile view = embed_run_to_file(d, models, blocks, out, [&](const RunFile& r) {
      seen = true;
      QVERIFY(!fs::exists(out));
      QCOMPARE(r.methods.size(), size_t(2));
      QVERIFY(r.methods[1].db_mu.empty() && r.methods[1].q_mu.empty());
      QCOMPARE(r.methods[1].q_sigma_sq.data, mem.methods[1].q_sigma_sq.data);
    });
    QVERIFY(seen);
    const RunFile back = read_run_file(out);
    QCOMPARE(back.methods.size(), size_t(2));
    QVERIFY(back.positives.indices == mem.positives.indices);
    for (size_t i = 0; i < 2; ++i) {
      const MethodRecord& a = back.methods[i];
      const MethodRecord& b = mem.methods[i];
      QCOMPARE(a.name, b.name);
      QCOMPARE(a.kind, b.kind);
      QCOMPARE(a.db_mu.data, b.db_mu.data);
      QCOMPARE(a.q_mu.data, b.q_mu.data);
      QCOMPARE(a.db_sigma_sq.data, b.db_sigma_sq.data);
      QCOMPARE(a.q_sigma_sq.data, b.q_sigma_sq.data);
      QCOMPARE(a.retrieval.preds.data, b.retrieval.preds.data);
      QCOMPARE(a.retrieval.dists.data, b.retrieval.dists.data);
      QCOMPARE(view.methods[i].retrieval.preds.data, b.retrieval.preds.data);
      KnnOptions ko;
      ko.k = 10;
      const Retrieval exact = knn_search(b.db_mu, b.q_mu, ko);
      QCOMPARE(a.retrieval.preds.data, exact.preds.data);
      QCOMPARE(a.retrieval.dists.data, exact.dists.data);
    }
    QCOMPARE(back.training.size(), mem.training.size());

    // Stopped while the database streams: no file, no temporary.
    const fs::path stopped = dir / "stopped.h5";
    JobContext ctx;
    ctx.stop = [&] {
      return fs::exists(dir) &&
             std::distance(fs::directory_iterator(dir), fs::directory_iterator{}) > 1;
    };
    QVERIFY_THROWS_EXCEPTION(Cancelled, embed_run_to_file(d, models, blocks, stopped, {}, ctx));
    // A failing evaluation before the commit leaves nothing either.
    EXPECT_STUN_ERROR(embed_run_to_file(d, models, blocks, stopped,
                                        [](const RunFile&) { throw StunError("no positives"); }),
                      "no positives", "no positives");
    QVERIFY(!fs::exists(stopped));
    QCOMPARE(std::distance(fs::directory_iterator(dir), fs::directory_iterator{}), 1L);
    // A missing folder is named before any embedding.
    EXPECT_STUN_ERROR(embed_run_to_file(d, models, blocks, dir / "nope" / "run.h5"),
                      (dir / "nope" / "run.h5").string(), "does not exist");
  }

  // Adding methods to a run streams: the run's own methods are copied a
  // block of rows at a time into a new file, the new ones embedded after
  // them; the run's arrays, positives, dates and curves are kept, and a
  // stop part-way leaves the file as it was, with no temporary.
  void addingToARunCopiesItsMethodsByBlocks() {
    const PlaceDataset d = testing::tiny_city_split(root_ / "city", "test");
    const fs::path dir = root_ / "added";
    fs::create_directories(dir);
    const fs::path path = dir / "run.h5";
    EmbedRunOptions blocks;
    blocks.block_rows = 7;  // 40 database images: five full blocks and a part
    embed_run_to_file(d, {{"teacher", root_ / "teacher.pt", false}}, blocks, path);
    const RunFile before = read_run_file(path);
    const RunFile existing = read_run_file(path, RunReadOptions(false));
    QVERIFY(existing.methods.front().db_mu.empty());
    const RunFile both = embed_run(
        d, {{"teacher", root_ / "teacher.pt", false}, {"stun", root_ / "stun.pt", false}}, {});
    const std::string bytes_before = read_text_file(path);

    // Stopped while the copy streams (the temporary exists): nothing changes.
    JobContext ctx;
    ctx.stop = [&] {
      return std::distance(fs::directory_iterator(dir), fs::directory_iterator{}) > 1;
    };
    const std::vector<ModelSpec> added = {{"stun", root_ / "stun.pt", false}};
    QVERIFY_THROWS_EXCEPTION(Cancelled,
                             add_methods_to_run_file(path, existing, added, blocks, ctx));
    QCOMPARE(read_text_file(path), bytes_before);
    QCOMPARE(std::distance(fs::directory_iterator(dir), fs::directory_iterator{}), 1L);
    // A name the run has already is refused, the file untouched.
    EXPECT_STUN_ERROR(
        add_methods_to_run_file(path, existing, {{"teacher", root_ / "stun.pt", false}}, blocks),
        path.string(), "appears twice");
    QCOMPARE(read_text_file(path), bytes_before);

    const RunFile view = add_methods_to_run_file(path, existing, added, blocks);
    QCOMPARE(view.methods.size(), size_t(2));
    const RunFile after = read_run_file(path);
    QCOMPARE(after.created, before.created);
    QCOMPARE(after.tool, before.tool);
    QCOMPARE(after.radius_m, before.radius_m);
    QVERIFY(after.positives.offsets == before.positives.offsets);
    QVERIFY(after.positives.indices == before.positives.indices);
    QCOMPARE(after.methods.size(), size_t(2));
    QCOMPARE(after.methods[0].name, std::string("teacher"));
    QCOMPARE(after.methods[1].name, std::string("stun"));
    // The copied method is its old self, array for array.
    const MethodRecord& was = before.methods[0];
    const MethodRecord& now = after.methods[0];
    QCOMPARE(now.kind, was.kind);
    QCOMPARE(now.db_mu.data, was.db_mu.data);
    QCOMPARE(now.q_mu.data, was.q_mu.data);
    QCOMPARE(now.db_sigma_sq.data, was.db_sigma_sq.data);
    QCOMPARE(now.q_sigma_sq.data, was.q_sigma_sq.data);
    QCOMPARE(now.retrieval.preds.data, was.retrieval.preds.data);
    QCOMPARE(now.retrieval.dists.data, was.retrieval.dists.data);
    // The added one is what embedding the two together gives.
    const MethodRecord& stun = after.methods[1];
    QCOMPARE(stun.db_mu.data, both.methods[1].db_mu.data);
    QCOMPARE(stun.db_sigma_sq.data, both.methods[1].db_sigma_sq.data);
    QCOMPARE(stun.q_sigma_sq.data, both.methods[1].q_sigma_sq.data);
    QCOMPARE(stun.retrieval.preds.data, both.methods[1].retrieval.preds.data);
    QCOMPARE(after.training.size(), both.training.size());
    QCOMPARE(std::distance(fs::directory_iterator(dir), fs::directory_iterator{}), 1L);
  }

  // An MSLS folder laid out by tests/python/msls_writer.py from the tiny
  // city (two cities with the same images and UTM positions): embedded city
  // by city, evaluated alone and pooled, described by stun info, exported as
  // an MSLS submission. Runs after embedCommandWritesARunFile (its models).
  void mslsFolderEmbedsCityByCity() {
    const fs::path msls = root_ / "msls";
    const std::string stun = qEnvironmentVariable("STUN_BINARY").toStdString();
    QProcess py;
    py.start("/usr/bin/python3",
             {qEnvironmentVariable("STUN_TEST_SOURCE_DIR") + "/python/msls_writer.py",
              QString::fromStdString((root_ / "city/structure/synthcity_test.mat").string()),
              QString::fromStdString((root_ / "city/database").string()),
              QString::fromStdString((root_ / "city/queries").string()),
              QString::fromStdString(msls.string()), "--city", "cph", "--city", "sf", "--test-city",
              "miami"});
    QVERIFY(py.waitForFinished(60000));
    QVERIFY2(py.exitCode() == 0, py.readAllStandardError().constData());
    auto run_stun = [&](const QStringList& args, QString* out = nullptr, QString* err = nullptr) {
      QProcess p;
      p.start(QString::fromStdString(stun), args);
      p.waitForFinished(180000);
      if (out) *out = p.readAllStandardOutput();
      if (err) *err = p.readAllStandardError();
      return p.exitCode();
    };
    QString out, err;
    QCOMPARE(run_stun({"info", QString::fromStdString(msls.string())}, &out, &err), 0);
    QVERIFY2(out.contains("train_val cities (2): cph, sf"), qPrintable(out));
    QVERIFY(out.contains("test cities (1"));
    QVERIFY(out.contains("view_direction: Forward"));
    QVERIFY(out.contains("panoramas left out"));

    const QString run = QString::fromStdString((root_ / "msls_run.h5").string());
    QCOMPARE(
        run_stun({"embed", "--data", QString::fromStdString(msls.string()), "--cities", "cph,sf",
                  "--model", QString::fromStdString("stun=" + (root_ / "stun.pt").string()),
                  "--out", run, "--threads", "2"},
                 &out, &err),
        0);
    QVERIFY2(out.contains("city cph: dataset msls (cph), radius 25 m"), qPrintable(out + err));
    QVERIFY(out.contains("city sf: dataset msls (sf)"));
    QVERIFY(out.contains("pooled, 2 cities"));
    QVERIFY(out.contains("view_direction=Sideways"));
    const RunFile r = read_run_file(run.toStdString());
    QCOMPARE(r.radius_m, 25.0);
    QVERIFY(partition_of(r.dataset));
    QVERIFY(find_attribute(r.dataset.q_attributes, "night"));
    // The two cities are the same images in the same places: evaluated
    // alone they agree, and the pool agrees with both. A ranking across
    // cities would find sf's images for cph's queries.
    const auto cities = evaluate_cities(r, {});
    QCOMPARE(cities.size(), size_t(2));
    const double r1 = cities[0].second.methods[0].second.recall.at(1);
    QCOMPARE(cities[1].second.methods[0].second.recall.at(1), r1);
    QVERIFY(std::fabs(evaluate_run(r).methods[0].second.recall.at(1) - r1) < 1e-12);
    const int64_t half = r.dataset.num_db() / 2;
    for (int64_t q = 0; q < r.dataset.num_queries(); ++q) {
      const bool sf = find_attribute(r.dataset.q_attributes, "city")->labels[size_t(q)] == "sf";
      for (int64_t k = 0; k < r.methods[0].retrieval.k(); ++k)
        QCOMPARE(r.methods[0].retrieval.preds(q, k) >= half, sf);
    }

    // eval: the metrics JSON has each city; the MSLS submission has keys.
    const QString js = QString::fromStdString((root_ / "msls.json").string());
    QCOMPARE(run_stun({"eval", run, "--json", js}, &out, &err), 0);
    const auto j = nlohmann::json::parse(std::ifstream(js.toStdString()));
    QVERIFY(j.contains("cities") && j["cities"].contains("cph") && j["cities"].contains("sf"));
    const QString sub = QString::fromStdString((root_ / "msls.txt").string());
    QCOMPARE(run_stun({"export", "predictions", run, "--method", "stun", "--format", "msls",
                       "--out", sub},
                      &out, &err),
             0);
    std::ifstream in(sub.toStdString());
    std::string line;
    std::getline(in, line);
    QVERIFY2(line.size() > 22 && line[22] == ' ' && line.find('/') == std::string::npos,
             line.c_str());

    // Bad input: a named message, exit 1, no run file.
    const QString bad = run + ".bad";
    QCOMPARE(
        run_stun({"embed", "--data", QString::fromStdString(msls.string()), "--cities", "miami",
                  "--model", QString::fromStdString("stun=" + (root_ / "stun.pt").string()),
                  "--out", bad},
                 &out, &err),
        1);
    QVERIFY2(err.contains("miami") && err.contains("without positions"), qPrintable(err));
    QVERIFY(!QFile::exists(bad));
    QCOMPARE(
        run_stun({"embed", "--data", QString::fromStdString(msls.string()), "--db-root",
                  QString::fromStdString(root_.string()), "--model",
                  QString::fromStdString("stun=" + (root_ / "stun.pt").string()), "--out", bad},
                 &out, &err),
        1);
    QVERIFY(err.contains("--db-root"));
    QVERIFY(!QFile::exists(bad));
  }

  // Tokyo 24/7 and Pittsburgh250k structure files: NetVLAD's field shapes
  // (cells Nx1, positions 2xN, numImages / numQueries, thresholds 25 / 625 /
  // 100) written by tests/python/netvlad_struct_writer.py from the tiny
  // city. Tokyo's database images are .png: the same pixels as the city's
  // .jpg decodes, so the run must equal embedCommandWritesARunFile's.
  void tokyoAndPittsburgh250kStructureFiles() {
    const fs::path tokyo = root_ / "tokyo";
    fs::create_directories(tokyo / "database");
    auto write_struct = [&](const char* kind, const fs::path& out) {
      QProcess py;
      py.start("/usr/bin/python3",
               {qEnvironmentVariable("STUN_TEST_SOURCE_DIR") + "/python/netvlad_struct_writer.py",
                QString::fromStdString((root_ / "city/structure/synthcity_test.mat").string()),
                QString::fromStdString(out.string()), "--kind", kind});
      return py.waitForFinished(60000) && py.exitCode() == 0;
    };
    QVERIFY(write_struct("tokyo247", tokyo / "tokyo247.mat"));
    QVERIFY(write_struct("pitts250k", root_ / "pitts250k_test.mat"));
    const PlaceDataset t = read_structure_file(tokyo / "tokyo247.mat");
    const PlaceDataset city = read_structure_file(root_ / "city/structure/synthcity_test.mat");
    QCOMPARE(t.split, std::string("test"));
    QCOMPARE(t.num_db(), city.num_db());
    QCOMPARE(t.utm_db.data, city.utm_db.data);
    QCOMPARE(t.stun_radius(), 10.0);
    QCOMPARE(t.pos_dist_thr, 25.0);
    for (size_t i = 0; i < t.db_images.size(); ++i) {
      QVERIFY(t.db_images[i].size() > 4 &&
              t.db_images[i].compare(t.db_images[i].size() - 4, 4, ".png") == 0);
      const cv::Mat img = cv::imread((root_ / "city/database" / city.db_images[i]).string());
      fs::create_directories((tokyo / "database" / t.db_images[i]).parent_path());
      QVERIFY(cv::imwrite((tokyo / "database" / t.db_images[i]).string(), img));
    }
    const PlaceDataset p = read_structure_file(root_ / "pitts250k_test.mat");
    QCOMPARE(p.name, std::string("pitts250k"));
    QVERIFY(p.db_images.front().rfind("000/", 0) == 0);
    QVERIFY(p.q_images.front().rfind("queries_real/000/", 0) == 0);
    QCOMPARE(p.num_queries(), city.num_queries());

    const QString run = QString::fromStdString((tokyo / "run.h5").string());
    QProcess e;
    e.start(qEnvironmentVariable("STUN_BINARY"),
            {"embed", "--data", QString::fromStdString((tokyo / "tokyo247.mat").string()),
             "--db-root", QString::fromStdString((tokyo / "database").string()), "--q-root",
             QString::fromStdString((root_ / "city/queries").string()), "--model",
             QString::fromStdString("stun=" + (root_ / "stun.pt").string()), "--out", run,
             "--threads", "2"});
    QVERIFY(e.waitForFinished(120000));
    QVERIFY2(e.exitCode() == 0, e.readAllStandardError().constData());
    const RunFile png = read_run_file(run.toStdString());
    const RunFile jpg = read_run_file((root_ / "run.h5").string());
    QCOMPARE(png.dataset.name, std::string("tokyo247"));
    QCOMPARE(png.methods[0].retrieval.preds.data, jpg.methods[1].retrieval.preds.data);
    QCOMPARE(evaluate_run(png).methods[0].second.recall.at(1),
             evaluate_run(jpg).methods[1].second.recall.at(1));
  }
};

QTEST_GUILESS_MAIN(EmbedTest)
#include "embed_test.moc"
