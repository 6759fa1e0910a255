#include "ui/charts/export.h"

#include <QBuffer>
#include <QCoreApplication>
#include <QGraphicsLayout>
#include <QGraphicsScene>
#include <QPageSize>
#include <QPainter>
#include <QPdfWriter>
#include <QSvgGenerator>

#include <cmath>
#include <functional>
#include <memory>

#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "ui/charts/figure.h"

namespace stun::ui {
namespace {

// Runs `draw` with the figure in a scene, laid out at its paper size; a
// temporary scene is used (and left again) when the figure has none.
void with_scene(Figure& figure, QSizeF paper_size,
                const std::function<void(QGraphicsScene&, const QRectF&)>& draw) {
  // Vector markers on paper, whatever the screen uses.
  struct Restore {
    Figure& f;
    bool light;
    ~Restore() { f.set_light_markers(light); }
  } restore{figure, figure.light_markers()};
  figure.set_light_markers(false);
  std::unique_ptr<QGraphicsScene> own;
  QGraphicsScene* scene = figure.scene();
  if (!scene) {
    own = std::make_unique<QGraphicsScene>();
    scene = own.get();
    scene->addItem(&figure);
  }
  lay_out(figure, paper_size);
  const QRectF source = figure.sceneBoundingRect();
  try {
    draw(*scene, source);
  } catch (...) {
    if (own) own->removeItem(&figure);
    throw;
  }
  if (own) own->removeItem(&figure);
}

void set_render_hints(QPainter& p) {
  p.setRenderHints(QPainter::Antialiasing | QPainter::TextAntialiasing |
                   QPainter::SmoothPixmapTransform);
}

}  // namespace

void lay_out(Figure& figure, QSizeF paper_size) {
  if (!paper_size.isEmpty()) figure.set_paper_size(paper_size);
  figure.resize(figure.paper_size());
  // Layouts and the charts' internal geometry update through posted
  // events; deliver them (no input events, no re-entry into user code).
  for (int pass = 0; pass < 3; ++pass) {
    if (figure.layout()) figure.layout()->activate();
    QCoreApplication::sendPostedEvents(nullptr, 0);
  }
}

QImage render_image(Figure& figure, double dpi, QSizeF paper_size) {
  QImage image;
  with_scene(figure, paper_size, [&](QGraphicsScene& scene, const QRectF& source) {
    const double scale = dpi / 72.0;
    const QSize pixels(int(std::lround(source.width() * scale)),
                       int(std::lround(source.height() * scale)));
    image = QImage(pixels, QImage::Format_ARGB32_Premultiplied);
    image.fill(Qt::white);
    const int dpm = int(std::lround(dpi / 0.0254));
    image.setDotsPerMeterX(dpm);
    image.setDotsPerMeterY(dpm);
    QPainter p(&image);
    set_render_hints(p);
    scene.render(&p, QRectF(QPointF(0, 0), QSizeF(pixels)), source, Qt::IgnoreAspectRatio);
  });
  return image;
}

void export_png(Figure& figure, const std::filesystem::path& path, double dpi, QSizeF paper_size) {
  if (!(dpi >= 10 && dpi <= 2400)) throw StunError("PNG resolution must be 10..2400 dpi");
  save_png(render_image(figure, dpi, paper_size), path);
}

void save_png(const QImage& image, const std::filesystem::path& path) {
  // Encoded in memory, written by the checked atomic writer: Qt's image,
  // SVG and PDF writers do not all report a failed write (a full disk), so
  // a torn file could otherwise replace a whole one.
  QBuffer bytes;
  bytes.open(QIODevice::WriteOnly);
  if (!image.save(&bytes, "PNG")) throw StunError(path.string() + ": cannot encode the PNG");
  write_text_atomically(path, bytes.data().toStdString());
}

void export_svg(Figure& figure, const std::filesystem::path& path, QSizeF paper_size) {
  QBuffer bytes;
  bytes.open(QIODevice::WriteOnly);
  {
    with_scene(figure, paper_size, [&](QGraphicsScene& scene, const QRectF& source) {
      QSvgGenerator svg;
      svg.setOutputDevice(&bytes);
      svg.setSize(source.size().toSize());
      svg.setViewBox(QRectF(QPointF(0, 0), source.size()));
      svg.setResolution(72);
      svg.setTitle(figure.title().isEmpty() ? figure.name() : figure.title());
      svg.setDescription("STUN Studio figure " + figure.name());
      QPainter p;
      if (!p.begin(&svg)) throw StunError(path.string() + ": cannot write the SVG file");
      set_render_hints(p);
      scene.render(&p, QRectF(QPointF(0, 0), source.size()), source, Qt::IgnoreAspectRatio);
      p.end();
    });
  }
  write_text_atomically(path, bytes.data().toStdString());
}

void export_pdf(Figure& figure, const std::filesystem::path& path, QSizeF paper_size) {
  QBuffer bytes;
  bytes.open(QIODevice::WriteOnly);
  {
    with_scene(figure, paper_size, [&](QGraphicsScene& scene, const QRectF& source) {
      constexpr int kResolution = 1200;
      QPdfWriter pdf(&bytes);
      pdf.setResolution(kResolution);
      pdf.setPageSize(QPageSize(source.size(), QPageSize::Point));
      pdf.setPageMargins(QMarginsF(0, 0, 0, 0));
      pdf.setTitle(figure.title().isEmpty() ? figure.name() : figure.title());
      pdf.setCreator("STUN Studio");
      QPainter p;
      if (!p.begin(&pdf)) throw StunError(path.string() + ": cannot write the PDF file");
      set_render_hints(p);
      const double scale = kResolution / 72.0;
      scene.render(&p, QRectF(0, 0, source.width() * scale, source.height() * scale), source,
                   Qt::IgnoreAspectRatio);
      p.end();
    });
  }
  write_text_atomically(path, bytes.data().toStdString());
}

}  // namespace stun::ui
