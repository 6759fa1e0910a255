#include "ui/gui/image_cache.h"

#include <QMetaObject>

#include "ui/charts/gallery.h"

namespace stun::ui {

ImageCache::ImageCache(qint64 max_bytes, int max_side, QObject* parent)
    : QObject(parent), cache_(max_bytes), max_side_(max_side) {
  pool_.setMaxThreadCount(2);
}

ImageCache::~ImageCache() {
  pool_.clear();
  pool_.waitForDone();
}

QImage ImageCache::load_full(const QString& path) { return load_image_file(path.toStdString()); }

QImage ImageCache::image(const QString& path) {
  if (QImage* hit = cache_.object(path)) return *hit;
  if (missing_.contains(path) || pending_.contains(path)) return {};
  if (path.isEmpty()) {
    missing_.insert(path);
    return {};
  }
  pending_.insert(path);
  const int side = max_side_;
  // The destructor waits for the pool, so `this` outlives every task; a
  // queued call to a destroyed object is dropped by Qt.
  pool_.start([this, path, side] {
    QImage img = load_full(path);
    if (!img.isNull() && side > 0 && std::max(img.width(), img.height()) > side)
      img = img.scaled(side, side, Qt::KeepAspectRatio, Qt::SmoothTransformation);
    QMetaObject::invokeMethod(
        this, [this, path, img] { deliver(path, img); }, Qt::QueuedConnection);
  });
  return {};
}

void ImageCache::deliver(const QString& path, const QImage& image) {
  pending_.remove(path);
  if (image.isNull()) {
    missing_.insert(path);
    emit failed(path);
    return;
  }
  cache_.insert(path, new QImage(image), qMax<qsizetype>(1, image.sizeInBytes()));
  emit loaded(path);
}

void ImageCache::wait_for_loads() { pool_.waitForDone(); }

}  // namespace stun::ui
