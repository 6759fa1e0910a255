// The torch.save reader (core/torchio/torch_file.h) on real files written by
// Python's torch.save: a torchvision ResNet-18 state_dict, a STUN-layout
// checkpoint with optimizer and scheduler state, every supported dtype, views
// with strides and offsets, deflated records; and on damaged files: truncated,
// corrupted, random, empty, legacy, foreign zips, hand-crafted hostile pickles
// and fuzzed archives, each of which must give a StunError naming the file.
//
// Python (with torch and torchvision) writes the files and, for each tensor,
// its contiguous bytes, which the loaded tensors must match bit for bit.
// STUN_PYTHON overrides the interpreter (default /usr/bin/python3).

// LibTorch before Qt: Qt's `slots` macro breaks ATen's headers.
#include <ATen/ATen.h>

#include <QProcess>
#include <QTemporaryDir>
#include <QtTest>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "core/torchio/torch_file.h"  // IWYU pragma: keep (after ATen, as above)
#include "core/util/error.h"
#include "tests/support/expect_error.h"

using namespace stun;
namespace fs = std::filesystem;

namespace {

const char* kMakeFiles = R"PY(
import collections, io, os, pickle, random, struct, sys, zipfile
import torch, torchvision

out = sys.argv[1]
torch.manual_seed(0)

def p(name):
    return os.path.join(out, name)

# name.ref: key, dtype, dims, byte count per line; name.bin: the bytes.
def write_ref(name, tensors):
    with open(p(name + '.ref'), 'w') as ref, open(p(name + '.bin'), 'wb') as data:
        for key, t in tensors.items():
            t = t.detach().contiguous()
            raw = t.reshape(-1).view(torch.uint8).numpy().tobytes()
            dims = ','.join(str(d) for d in t.shape)
            ref.write('%s\t%s\t%s\t%d\n' % (key, str(t.dtype), dims, len(raw)))
            data.write(raw)

# torchvision ResNet-18, random weights.
resnet = torchvision.models.resnet18()
torch.save(resnet.state_dict(), p('resnet18.pt'))
write_ref('resnet18', resnet.state_dict())

# A STUN-layout student checkpoint as the released ckpt.pth.tar.
class GeM(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.p = torch.nn.Parameter(torch.ones(1) * 3)

class Student(torch.nn.Module):
    def __init__(self):
        super().__init__()
        body = list(torchvision.models.resnet18().children())[:-2]
        self.backbone = torch.nn.Sequential(*body, GeM())
        self.var_head = torch.nn.Sequential(torch.nn.Linear(512, 1))

student = Student()
opt = torch.optim.Adam(student.parameters(), lr=1e-4, weight_decay=1e-3)
for q in student.parameters():
    q.grad = torch.randn_like(q)
opt.step()
sched = torch.optim.lr_scheduler.StepLR(opt, step_size=5, gamma=0.5)
torch.save({'epoch': 3, 'step': 7, 'state_dict': student.state_dict(),
            'optimizer': opt.state_dict(), 'scheduler': sched.state_dict(),
            'best_recall': 0.8125, 'lr': 1e-4, 'arch': 'resnet18-stun', 'frozen': True},
           p('ckpt.pth.tar'))
write_ref('ckpt', student.state_dict())

# Every supported dtype, special values, views, shared storage.
g = torch.Generator().manual_seed(1)
f32 = torch.randn(3, 4, generator=g)
f32[0, 0] = float('nan'); f32[0, 1] = float('inf'); f32[0, 2] = -0.0; f32[0, 3] = 1e-40
base = torch.arange(20, dtype=torch.float64) * 1.5
d = collections.OrderedDict()
d['f32'] = f32
d['f64'] = torch.randn(5, dtype=torch.float64, generator=g)
d['f16'] = torch.randn(2, 3, generator=g).half()
d['bf16'] = torch.randn(4, generator=g).bfloat16()
d['i64'] = torch.tensor([-2**63, 2**63 - 1, 0, -1], dtype=torch.int64)
d['i32'] = torch.randint(-2**31, 2**31 - 1, (7,), dtype=torch.int32, generator=g)
d['i16'] = torch.randint(-2**15, 2**15 - 1, (3, 2), dtype=torch.int16, generator=g)
d['i8'] = torch.randint(-128, 127, (5,), dtype=torch.int8, generator=g)
d['u8'] = torch.randint(0, 255, (2, 2, 2), dtype=torch.uint8, generator=g)
d['bool'] = torch.randn(9, generator=g) > 0
d['transposed'] = torch.arange(12, dtype=torch.float32).reshape(3, 4).t()
d['shared_slice'] = base[3:8]
d['shared_block'] = base.view(4, 5)[1:, 2:]
d['shared_whole'] = base
d['scalar'] = torch.tensor(2.5)
d['empty'] = torch.zeros(0, 3)
d['expanded'] = torch.tensor([1.0, 2.0, 3.0]).expand(4, 3)
d['ones'] = torch.ones(1, 1, 3)
d['param'] = torch.nn.Parameter(torch.randn(2, 2, generator=g))
torch.save(d, p('dtypes.pt'))
write_ref('dtypes', d)

# The same archive with deflated records.
with zipfile.ZipFile(p('dtypes.pt')) as src, \
     zipfile.ZipFile(p('deflated.pt'), 'w', zipfile.ZIP_DEFLATED) as dst:
    for info in src.infolist():
        dst.writestr(info.filename, src.read(info.filename))

# Where data.pkl's and the first storage's bytes start in dtypes.pt.
with zipfile.ZipFile(p('dtypes.pt')) as z, open(p('dtypes.pt'), 'rb') as raw, \
     open(p('offsets.txt'), 'w') as f:
    for name in ('dtypes/data.pkl', 'dtypes/data/0'):
        info = z.getinfo(name)
        raw.seek(info.header_offset)
        header = raw.read(30)
        n, e = struct.unpack('<HH', header[26:30])
        f.write('%s %d %d\n' % (name, info.header_offset + 30 + n + e, info.file_size))

small = collections.OrderedDict(w=torch.ones(2, 2))
torch.save(small, p('legacy.pt'), _use_new_zipfile_serialization=False)
torch.save({'z': torch.zeros(3, dtype=torch.complex64)}, p('complex.pt'))
torch.jit.script(torch.nn.Linear(2, 2)).save(p('scripted.pt'))
with zipfile.ZipFile(p('other.zip'), 'w') as z:
    z.writestr('hello.txt', 'not a torch file')
with open(p('plain.pkl'), 'wb') as f:
    pickle.dump({'a': 1}, f, protocol=2)

# Hand-made archives whose pickles torch.save would never write.
class Storage:
    def __init__(self, key, kind, numel, pid=None):
        self.key, self.kind, self.numel, self.pid = key, kind, numel, pid

class Tensor:
    def __init__(self, storage, offset, size, stride):
        self.args = (storage, offset, size, stride, False, collections.OrderedDict())
    def __reduce__(self):
        return (torch._utils._rebuild_tensor_v2, self.args)

class Pickler(pickle.Pickler):
    def persistent_id(self, obj):
        if isinstance(obj, Storage):
            return obj.pid or ('storage', obj.kind, obj.key, 'cpu', obj.numel)
        return None

def craft(name, obj=None, records=None, raw=None, extra=None):
    if raw is None:
        buf = io.BytesIO()
        Pickler(buf, protocol=2).dump(obj)
        raw = buf.getvalue()
    with zipfile.ZipFile(p(name + '.pt'), 'w', zipfile.ZIP_STORED) as z:
        z.writestr('craft/data.pkl', raw)
        for key, data in (records or {}).items():
            z.writestr('craft/data/' + key, data)
        for key, data in (extra or {}).items():
            z.writestr('craft/' + key, data)
        z.writestr('craft/version', '3\n')

F = torch.FloatStorage
six = {'0': bytes(24)}
craft('ok', {'t': Tensor(Storage('0', F, 6), 1, (2, 2), (2, 1))}, six, extra={'byteorder': 'little'})
craft('big_endian', {'t': Tensor(Storage('0', F, 6), 1, (2, 2), (2, 1))}, six,
      extra={'byteorder': 'big'})
craft('too_small', {'t': Tensor(Storage('0', F, 6), 0, (3, 3), (3, 1))}, six)
craft('offset_past', {'t': Tensor(Storage('0', F, 6), 5, (2,), (1,))}, six)
craft('negative_stride', {'t': Tensor(Storage('0', F, 6), 5, (2,), (-1,))}, six)
craft('missing_record', {'t': Tensor(Storage('9', F, 6), 0, (6,), (1,))}, six)
craft('numel_mismatch', {'t': Tensor(Storage('0', F, 10), 0, (6,), (1,))}, six)
craft('bad_bool', {'t': Tensor(Storage('0', torch.BoolStorage, 3), 0, (3,), (1,))},
      {'0': b'\x00\x01\x02'})
craft('expanded_bomb', {'t': Tensor(Storage('0', F, 1), 0, (1 << 20, 1 << 20), (0, 0))},
      {'0': bytes(4)})
craft('bad_persid', {'t': Tensor(Storage('0', F, 6, pid=('storage', 'x')), 0, (6,), (1,))}, six)
craft('not_tensor', {'state_dict': {'a': 'x'}})
craft('top_list', [1, 2])
craft('no_tensors', {'model': {'x': 1}, 'epoch': 1})
craft('opcode_int', raw=b'\x80\x02I1\n.')
craft('deep_tuple', raw=b'\x80\x02]' + b'\x85' * 500000 + b'.')
craft('stack_bomb', raw=b'\x80\x02' + b'N' * (1 << 21) + b'.')
craft('bad_memo', raw=b'\x80\x02h\x05.')
craft('no_stop', raw=b'\x80\x02}')
craft('huge_string', raw=b'\x80\x02X\xff\xff\xff\x7f')
craft('underflow', raw=b'\x80\x02N(s.')

# Fuzzed pickles (valid CRCs, so the pickle machine sees every mutation).
rng = random.Random(5)
with zipfile.ZipFile(p('dtypes.pt')) as z:
    names = [i.filename for i in z.infolist()]
    blobs = {n: z.read(n) for n in names}
pkl = blobs['dtypes/data.pkl']
os.makedirs(p('fuzz'), exist_ok=True)
for k in range(300):
    b = bytearray(pkl)
    kind = k % 4
    if kind == 0:
        for _ in range(rng.randint(1, 4)):
            b[rng.randrange(len(b))] = rng.randrange(256)
    elif kind == 1:
        b = b[:rng.randrange(len(b))]
    elif kind == 2:
        i = rng.randrange(len(b)); del b[i:i + rng.randint(1, 8)]
    else:
        i = rng.randrange(len(b)); j = rng.randrange(len(b)); b[i:i] = b[j:j + rng.randint(1, 16)]
    with zipfile.ZipFile(p('fuzz/%03d.pt' % k), 'w', zipfile.ZIP_STORED) as z:
        for n in names:
            z.writestr(n, bytes(b) if n == 'dtypes/data.pkl' else blobs[n])
)PY";

std::string python() {
  const QByteArray env = qgetenv("STUN_PYTHON");
  return env.isEmpty() ? "/usr/bin/python3" : env.toStdString();
}

// The message of the StunError `fn` throws, or "" when it returns normally.
#define EXPECT_TORCH_ERROR(file, part) \
  EXPECT_STUN_ERROR(read_torch_file((file).string()), (file).string(), part)

std::string slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void write_file(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), std::streamsize(bytes.size()));
}

struct RefTensor {
  std::string key;
  at::ScalarType dtype;
  std::vector<int64_t> dims;
  std::string bytes;
};

std::vector<RefTensor> read_ref(const fs::path& dir, const std::string& name) {
  static const std::map<std::string, at::ScalarType> dtypes = {
      {"torch.float32", at::kFloat}, {"torch.float64", at::kDouble},
      {"torch.float16", at::kHalf},  {"torch.bfloat16", at::kBFloat16},
      {"torch.int64", at::kLong},    {"torch.int32", at::kInt},
      {"torch.int16", at::kShort},   {"torch.int8", at::kChar},
      {"torch.uint8", at::kByte},    {"torch.bool", at::kBool}};
  std::ifstream ref(dir / (name + ".ref"));
  const std::string data = slurp(dir / (name + ".bin"));
  std::vector<RefTensor> out;
  std::string line;
  size_t offset = 0;
  while (std::getline(ref, line)) {
    std::vector<std::string> fields;
    std::stringstream ss(line);
    for (std::string f; std::getline(ss, f, '\t');) fields.push_back(f);
    if (fields.size() == 3) fields.insert(fields.begin() + 2, "");  // a 0-dim tensor
    RefTensor t;
    t.key = fields.at(0);
    t.dtype = dtypes.at(fields.at(1));
    std::stringstream dims(fields.at(2));
    for (std::string d; std::getline(dims, d, ',');) t.dims.push_back(std::stoll(d));
    const size_t n = std::stoull(fields.at(3));
    t.bytes = data.substr(offset, n);
    offset += n;
    out.push_back(std::move(t));
  }
  return out;
}

// Every loaded tensor has the reference's key (in order), dtype, shape and bytes.
void compare_with_reference(const TorchFile& file, const std::vector<RefTensor>& ref) {
  QCOMPARE(file.tensors.size(), ref.size());
  for (size_t k = 0; k < ref.size(); ++k) {
    const TorchFileEntry& e = file.tensors[k];
    const std::string where = "tensor " + ref[k].key;
    QCOMPARE(e.key, ref[k].key);
    QVERIFY2(e.tensor.scalar_type() == ref[k].dtype, where.c_str());
    QVERIFY2(e.tensor.sizes().vec() == ref[k].dims, where.c_str());
    QVERIFY2(e.tensor.is_contiguous(), where.c_str());
    QVERIFY2(!e.tensor.requires_grad(), where.c_str());
    const size_t nbytes = size_t(e.tensor.numel()) * e.tensor.element_size();
    QCOMPARE(nbytes, ref[k].bytes.size());
    QVERIFY2(nbytes == 0 || std::memcmp(e.tensor.data_ptr(), ref[k].bytes.data(), nbytes) == 0,
             ("bytes differ for " + where).c_str());
  }
}

std::map<std::string, std::pair<uint64_t, uint64_t>> read_offsets(const fs::path& dir) {
  std::map<std::string, std::pair<uint64_t, uint64_t>> out;
  std::ifstream in(dir / "offsets.txt");
  std::string name;
  uint64_t offset = 0, size = 0;
  while (in >> name >> offset >> size) out[name] = {offset, size};
  return out;
}

// Loading either succeeds or throws a StunError naming the file; anything
// else (another exception type, a crash) fails the test.
bool loads_or_names_file(const fs::path& path) {
  try {
    read_torch_file(path);
    return true;
  } catch (const StunError& e) {
    if (std::string(e.what()).find(path.string()) == std::string::npos)
      qWarning("error without the file name: %s", e.what());
    return std::string(e.what()).find(path.string()) != std::string::npos;
  } catch (const std::exception& e) {
    qWarning("%s: unexpected exception: %s", path.string().c_str(), e.what());
    return false;
  }
}

}  // namespace

class TorchFileTest : public QObject {
  Q_OBJECT

 private slots:
  void initTestCase() {
    QVERIFY(dir_.isValid());
    dir = fs::path(dir_.path().toStdString());
    QProcess probe;
    probe.start(QString::fromStdString(python()), {"-c", "import torch, torchvision"});
    if (!probe.waitForFinished(120000) || probe.exitStatus() != QProcess::NormalExit ||
        probe.exitCode() != 0)
      QSKIP("python3 with torch and torchvision is not available (set STUN_PYTHON)");
    write_file(dir / "make_files.py", kMakeFiles);
    QProcess make;
    make.start(QString::fromStdString(python()),
               {QString::fromStdString((dir / "make_files.py").string()), dir_.path()});
    QVERIFY(make.waitForFinished(300000));
    QVERIFY2(make.exitStatus() == QProcess::NormalExit && make.exitCode() == 0,
             make.readAllStandardError().constData());
  }

  void resnet18StateDict() {
    const TorchFile file = read_torch_file(dir / "resnet18.pt");
    compare_with_reference(file, read_ref(dir, "resnet18"));
    QCOMPARE(file.tensors.front().key, std::string("conv1.weight"));
    QCOMPARE(file.tensors.back().key, std::string("fc.bias"));
    QVERIFY(file.meta.empty());
  }

  void stunCheckpoint() {
    const TorchFile file = read_torch_file(dir / "ckpt.pth.tar");
    // Only state_dict's tensors: the optimizer's moments are skipped.
    compare_with_reference(file, read_ref(dir, "ckpt"));
    std::vector<std::string> keys;
    for (const auto& e : file.tensors) keys.push_back(e.key);
    for (const char* key :
         {"backbone.0.weight", "backbone.1.running_var", "backbone.4.0.conv1.weight",
          "backbone.7.1.bn2.bias", "backbone.8.p", "var_head.0.weight", "var_head.0.bias"})
      QVERIFY2(std::find(keys.begin(), keys.end(), key) != keys.end(), key);
    const std::map<std::string, std::string> expected = {{"epoch", "3"},
                                                         {"step", "7"},
                                                         {"best_recall", "0.8125"},
                                                         {"lr", "0.0001"},
                                                         {"arch", "resnet18-stun"},
                                                         {"frozen", "true"}};
    QCOMPARE(file.meta, expected);
  }

  void everyDtypeAndView() {
    const TorchFile file = read_torch_file(dir / "dtypes.pt");
    compare_with_reference(file, read_ref(dir, "dtypes"));
    QVERIFY(file.meta.empty());
  }

  void deflatedRecords() {
    const TorchFile file = read_torch_file(dir / "deflated.pt");
    compare_with_reference(file, read_ref(dir, "dtypes"));
  }

  // Tensors that share a storage in the file are separate tensors here.
  void sharedStorageIsCopied() {
    TorchFile file = read_torch_file(dir / "dtypes.pt");
    std::map<std::string, at::Tensor> t;
    for (auto& e : file.tensors) t[e.key] = e.tensor;
    QCOMPARE(t["shared_slice"].data_ptr<double>()[0], 4.5);
    t["shared_whole"].fill_(-1.0);
    QCOMPARE(t["shared_slice"].data_ptr<double>()[0], 4.5);
    QCOMPARE(t["shared_block"].data_ptr<double>()[0], 7 * 1.5);
  }

  void craftedViewWithOffset() {
    const TorchFile file = read_torch_file(dir / "ok.pt");
    QCOMPARE(file.tensors.size(), size_t(1));
    QVERIFY(file.tensors[0].tensor.sizes().vec() == std::vector<int64_t>({2, 2}));
  }

  void badFiles_data() {
    QTest::addColumn<QString>("file");
    QTest::addColumn<QString>("part");
    QTest::newRow("legacy") << "legacy.pt"
                            << "_use_new_zipfile_serialization=False";
    QTest::newRow("complex") << "complex.pt"
                             << "unsupported dtype (torch.ComplexFloatStorage)";
    QTest::newRow("torchscript") << "scripted.pt"
                                 << "TorchScript";
    QTest::newRow("other zip") << "other.zip"
                               << "not a torch.save file";
    QTest::newRow("plain pickle") << "plain.pkl"
                                  << "plain Python pickle";
    QTest::newRow("missing") << "no_such_file.pt"
                             << "cannot open";
    QTest::newRow("big endian") << "big_endian.pt"
                                << "byte order 'big'";
    QTest::newRow("too small") << "too_small.pt"
                               << "needs 9 elements";
    QTest::newRow("offset past end") << "offset_past.pt"
                                     << "needs 7 elements";
    QTest::newRow("negative stride") << "negative_stride.pt"
                                     << "negative size or stride";
    QTest::newRow("missing record") << "missing_record.pt"
                                    << "not in the archive";
    QTest::newRow("numel mismatch") << "numel_mismatch.pt"
                                    << "declares 10 elements";
    QTest::newRow("bad bool") << "bad_bool.pt"
                              << "other than 0 or 1";
    QTest::newRow("expanded bomb") << "expanded_bomb.pt"
                                   << "expands its storage";
    QTest::newRow("bad persistent id") << "bad_persid.pt"
                                       << "persistent id";
    QTest::newRow("not a tensor") << "not_tensor.pt"
                                  << "entry 'a' is a string, not a tensor";
    QTest::newRow("top-level list") << "top_list.pt"
                                    << "holds a list";
    QTest::newRow("no tensors") << "no_tensors.pt"
                                << "holds no tensors";
    QTest::newRow("opcode INT") << "opcode_int.pt"
                                << "unsupported pickle opcode INT";
    QTest::newRow("deep tuple") << "deep_tuple.pt"
                                << "holds a tuple";
    QTest::newRow("stack bomb") << "stack_bomb.pt"
                                << "stack grows too large";
    QTest::newRow("bad memo") << "bad_memo.pt"
                              << "memo entry 5";
    QTest::newRow("no STOP") << "no_stop.pt"
                             << "without a STOP";
    QTest::newRow("huge string") << "huge_string.pt"
                                 << "truncated";
    QTest::newRow("stack underflow") << "underflow.pt"
                                     << "underflow";
  }

  void badFiles() {
    QFETCH(QString, file);
    QFETCH(QString, part);
    EXPECT_TORCH_ERROR(dir / file.toStdString(), part.toStdString());
  }

  void emptyFile() {
    write_file(dir / "empty.pt", "");
    EXPECT_TORCH_ERROR(dir / "empty.pt", "empty");
  }

  void truncatedFiles() {
    const std::string resnet = slurp(dir / "resnet18.pt");
    write_file(dir / "half.pt", resnet.substr(0, resnet.size() / 2));
    EXPECT_TORCH_ERROR(dir / "half.pt", "truncated");
    // Cut anywhere, including inside the central directory.
    const std::string small = slurp(dir / "dtypes.pt");
    for (size_t cut = 1; cut < small.size(); cut += std::max<size_t>(1, small.size() / 97)) {
      write_file(dir / "cut.pt", small.substr(0, cut));
      QVERIFY2(!stun::testing::error_of([&] { read_torch_file(dir / "cut.pt"); }).empty(),
               ("cut at " + std::to_string(cut)).c_str());
    }
    write_file(dir / "cut.pt", small.substr(0, small.size() - 1));
    EXPECT_TORCH_ERROR(dir / "cut.pt", "truncated");
  }

  void corruptedBytesFailTheCrc() {
    const std::string good = slurp(dir / "dtypes.pt");
    const auto offsets = read_offsets(dir);
    for (const char* record : {"dtypes/data.pkl", "dtypes/data/0"}) {
      const auto [offset, size] = offsets.at(record);
      QVERIFY(size > 4);
      std::string bad = good;
      bad[offset + size / 2] = char(bad[offset + size / 2] ^ 0x5A);
      write_file(dir / "corrupt.pt", bad);
      EXPECT_TORCH_ERROR(dir / "corrupt.pt", "CRC");
      EXPECT_TORCH_ERROR(dir / "corrupt.pt", record);
    }
  }

  void randomBytes() {
    std::mt19937 rng(7);
    for (size_t size : {1, 3, 21, 22, 100, 5000, 70000}) {
      std::string bytes(size, '\0');
      for (char& c : bytes) c = char(rng() & 0xFF);
      write_file(dir / "random.pt", bytes);
      EXPECT_TORCH_ERROR(dir / "random.pt", "");
      // Random bytes behind a zip signature.
      bytes.replace(0, std::min<size_t>(4, size), std::string("PK\x03\x04", 4), 0,
                    std::min<size_t>(4, size));
      write_file(dir / "random.pt", bytes);
      EXPECT_TORCH_ERROR(dir / "random.pt", "");
    }
  }

  // Mutated pickles with valid CRCs: each loads or gives a StunError.
  void fuzzedPickles() {
    int loaded = 0, rejected = 0;
    for (const auto& entry : fs::directory_iterator(dir / "fuzz")) {
      QVERIFY2(loads_or_names_file(entry.path()), entry.path().c_str());
      ++(stun::testing::error_of([&] { read_torch_file(entry.path()); }).empty() ? loaded
                                                                                 : rejected);
    }
    QCOMPARE(loaded + rejected, 300);
    QVERIFY(rejected > 100);
  }

  // Bytes flipped anywhere in the archive (headers, central directory, data).
  void fuzzedArchiveBytes() {
    const std::string good = slurp(dir / "dtypes.pt");
    std::mt19937 rng(11);
    for (int k = 0; k < 300; ++k) {
      std::string bad = good;
      const int flips = 1 + int(rng() % 4);
      // Half of the mutations hit the last 2 kB: local headers, central directory, EOCD.
      for (int f = 0; f < flips; ++f) {
        const size_t at = (k % 2) ? rng() % bad.size() : bad.size() - 1 - rng() % 2048;
        bad[at] = char(rng() & 0xFF);
      }
      write_file(dir / "flipped.pt", bad);
      QVERIFY2(loads_or_names_file(dir / "flipped.pt"), ("mutation " + std::to_string(k)).c_str());
    }
  }

 private:
  QTemporaryDir dir_;
  fs::path dir;
};

QTEST_MAIN(TorchFileTest)
#include "torch_file_test.moc"
