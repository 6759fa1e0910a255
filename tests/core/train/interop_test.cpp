// PyTorch interop: Debian's python3-torch builds a torchvision ResNet-18
// with random weights (tests/python/stun_reference.py), saves its
// state_dict, a STUN-layout student checkpoint and TorchScript versions of
// both networks, and embeds test images. The project loads every file
// (architecture recognised from the file), embeds the same images and must
// agree with PyTorch to 1e-4 relative: per image, the largest absolute
// difference over the largest absolute reference value.

#include <QProcess>
#include <QTemporaryDir>
#include <QtTest>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "core/io/npy.h"
#include "core/train/embed.h"
#include "core/train/model_file.h"
#include "core/util/error.h"

using namespace stun;
namespace fs = std::filesystem;

namespace {

constexpr int kSize = 64;
constexpr int kImages = 6;
constexpr double kTolerance = 1e-4;

std::string python() {
  const QByteArray env = qgetenv("STUN_PYTHON");
  return env.isEmpty() ? "/usr/bin/python3" : env.toStdString();
}

// Largest per-row relative difference max|a-b| / max|b|.
double relative_difference(const MatrixF& a, const MatrixF& b) {
  double worst = 0;
  for (int64_t r = 0; r < b.rows; ++r) {
    double diff = 0, scale = 0;
    for (int64_t c = 0; c < b.cols; ++c) {
      diff = std::max(diff, std::abs(double(a(r, c)) - double(b(r, c))));
      scale = std::max(scale, std::abs(double(b(r, c))));
    }
    worst = std::max(worst, diff / std::max(scale, 1e-30));
  }
  return worst;
}

}  // namespace

class InteropTest : public QObject {
  Q_OBJECT
  QTemporaryDir dir_;
  fs::path root_;
  std::vector<std::string> names_;

  Embeddings embed(const fs::path& file, LoadedModel* loaded = nullptr,
                   bool channels_last = false) {
    LoadedModel m = load_model(file, kSize);
    if (loaded) *loaded = m;
    EmbedOptions eo;
    eo.input_size = kSize;
    eo.batch = 4;  // two batches, the second partial
    eo.channels_last = channels_last;
    return embed_images(Embedder(m), root_, names_, eo, "interop");
  }

 private Q_SLOTS:
  void initTestCase() {
    QVERIFY(dir_.isValid());
    root_ = dir_.path().toStdString();
    const QString script =
        qEnvironmentVariable("STUN_TEST_SOURCE_DIR") + "/python/stun_reference.py";
    QVERIFY2(QFileInfo::exists(script),
             "STUN_TEST_SOURCE_DIR does not hold python/stun_reference.py");
    QProcess p;
    p.start(QString::fromStdString(python()),
            {script, "models", QString::fromStdString(root_.string()), "--arch", "resnet18",
             "--size", QString::number(kSize), "--images", QString::number(kImages)});
    QVERIFY(p.waitForFinished(600000));
    QVERIFY2(p.exitStatus() == QProcess::NormalExit && p.exitCode() == 0,
             ("the PyTorch reference failed (scripts/setup.sh --test installs python3-torch and "
              "python3-torchvision): " +
              p.readAllStandardError().toStdString())
                 .c_str());
    for (int i = 0; i < kImages; ++i) names_.push_back("img_" + std::to_string(i) + ".png");
  }

  void stunLayoutStudentMatchesPyTorch() {
    LoadedModel m;
    const Embeddings e = embed(root_ / "ckpt.pth.tar", &m);
    QCOMPARE(m.info.source, std::string("torch.save (STUN layout)"));
    QVERIFY(m.info.net.arch == BackboneArch::kResNet18);
    QVERIFY(m.info.net.has_variance);
    const MatrixF mu = read_npy_f32(root_ / "expected_mu.npy");
    const MatrixF var = read_npy_f32(root_ / "expected_sigma_sq.npy");
    QCOMPARE(e.mu.rows, int64_t(kImages));
    QCOMPARE(e.mu.cols, int64_t(512));
    const double dmu = relative_difference(e.mu, mu), dvar = relative_difference(e.sigma_sq, var);
    qInfo("STUN-layout student: mu %.2e, sigma_sq %.2e relative", dmu, dvar);
    QVERIFY2(dmu <= kTolerance, std::to_string(dmu).c_str());
    QVERIFY2(dvar <= kTolerance, std::to_string(dvar).c_str());
    // The variances are not all equal: the head's weights reached the net.
    const auto [lo, hi] = std::minmax_element(e.sigma_sq.data.begin(), e.sigma_sq.data.end());
    QVERIFY(*hi - *lo > 1e-3);
  }

  // stun embed runs networks in channels-last layout: same numbers.
  void channelsLastMatchesPyTorch() {
    const Embeddings e = embed(root_ / "ckpt.pth.tar", nullptr, true);
    const double dmu = relative_difference(e.mu, read_npy_f32(root_ / "expected_mu.npy"));
    const double dvar =
        relative_difference(e.sigma_sq, read_npy_f32(root_ / "expected_sigma_sq.npy"));
    qInfo("channels-last student: mu %.2e, sigma_sq %.2e relative", dmu, dvar);
    QVERIFY2(dmu <= kTolerance, std::to_string(dmu).c_str());
    QVERIFY2(dvar <= kTolerance, std::to_string(dvar).c_str());
  }

  void torchvisionStateDictMatchesPyTorch() {
    LoadedModel m;
    const Embeddings e = embed(root_ / "torchvision.pth", &m);
    QCOMPARE(m.info.source, std::string("torch.save (torchvision resnet)"));
    QVERIFY(!m.info.net.has_variance);
    QCOMPARE(e.sigma_sq.cols, int64_t(0));
    const double d = relative_difference(e.mu, read_npy_f32(root_ / "expected_teacher_mu.npy"));
    qInfo("torchvision state_dict: mu %.2e relative", d);
    QVERIFY2(d <= kTolerance, std::to_string(d).c_str());
  }

  void torchScriptStudentMatchesPyTorch() {
    LoadedModel m;
    const Embeddings e = embed(root_ / "student_script.pt", &m);
    QCOMPARE(m.info.source, std::string("TorchScript"));
    QVERIFY(!m.net);
    QCOMPARE(m.info.dim, int64_t(512));
    QCOMPARE(m.info.sigma_dim, int64_t(512));
    QCOMPARE(m.info.kind, std::string("stun"));
    const double dmu = relative_difference(e.mu, read_npy_f32(root_ / "expected_mu.npy"));
    const double dvar =
        relative_difference(e.sigma_sq, read_npy_f32(root_ / "expected_sigma_sq.npy"));
    qInfo("TorchScript student: mu %.2e, sigma_sq %.2e relative", dmu, dvar);
    QVERIFY2(dmu <= kTolerance, std::to_string(dmu).c_str());
    QVERIFY2(dvar <= kTolerance, std::to_string(dvar).c_str());
  }

  void torchScriptTeacherReturnsMuOnly() {
    LoadedModel m;
    const Embeddings e = embed(root_ / "teacher_script.pt", &m);
    QCOMPARE(m.info.sigma_dim, int64_t(0));
    QCOMPARE(m.info.kind, std::string("teacher"));
    QCOMPARE(e.sigma_sq.cols, int64_t(0));
    const double d = relative_difference(e.mu, read_npy_f32(root_ / "expected_teacher_mu.npy"));
    QVERIFY2(d <= kTolerance, std::to_string(d).c_str());
  }

  void torchScriptCannotBeTrained() {
    const LoadedModel m = load_model(root_ / "student_script.pt", kSize);
    try {
      trainable_net(m, "student_script.pt");
      QFAIL("no error for training a TorchScript model");
    } catch (const StunError& e) {
      QVERIFY(std::string(e.what()).find("TorchScript") != std::string::npos);
    }
  }

  void damagedTorchScriptIsAClearError() {
    // Keep the archive's records but cut the file in half: still recognised
    // as an archive only if its central directory survives, so either error
    // must name the file.
    const fs::path bad = root_ / "cut_script.pt";
    fs::copy_file(root_ / "student_script.pt", bad);
    fs::resize_file(bad, fs::file_size(bad) / 2);
    try {
      load_model(bad, kSize);
      QFAIL("no error for a truncated TorchScript file");
    } catch (const StunError& e) {
      QVERIFY2(std::string(e.what()).find(bad.string()) != std::string::npos, e.what());
    }
  }
};

QTEST_GUILESS_MAIN(InteropTest)
#include "interop_test.moc"
