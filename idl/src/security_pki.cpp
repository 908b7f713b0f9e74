// `navsafe security init DIR`: a CA, one identity per role and the signed
// governance and permissions documents, made with libcrypto (OpenSSL 3).
//
// libcrypto rather than the `openssl` command: no program to find at run
// time (the container image needs none), errors become a Status naming the
// file, and the certificate subjects come from the same builder that maps a
// remote GUID prefix back to its role (security_openssl.h), so the two
// cannot drift apart.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <openssl/rand.h>
#include <openssl/x509v3.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <string>

#include "navsafe/idl/security.h"
#include "security_openssl.h"

namespace navsafe {
namespace dds {

namespace {

namespace fs = std::filesystem;

// Writes `data` to `path` atomically (a temporary file, fsync, rename),
// with `mode`.
Status WriteFileAtomic(const std::string& path, const std::string& data, mode_t mode) {
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, mode);
  if (fd < 0) return Status::IoError("cannot write '" + tmp + "': " + std::strerror(errno));
  ::fchmod(fd, mode);
  size_t done = 0;
  while (done < data.size()) {
    const ssize_t n = ::write(fd, data.data() + done, data.size() - done);
    if (n <= 0) {
      const int e = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      return Status::IoError("cannot write '" + tmp + "': " + std::strerror(e));
    }
    done += size_t(n);
  }
  const bool synced = ::fsync(fd) == 0;
  if (::close(fd) != 0 || !synced || ::rename(tmp.c_str(), path.c_str()) != 0) {
    const int e = errno;
    ::unlink(tmp.c_str());
    return Status::IoError("cannot write '" + path + "': " + std::strerror(e));
  }
  return Status::Ok();
}

std::string BioText(BIO* b) {
  char* data = nullptr;
  const long len = BIO_get_mem_data(b, &data);
  return len > 0 ? std::string(data, size_t(len)) : std::string();
}

std::string CertPem(X509* c) {
  ssl::Bio b(BIO_new(BIO_s_mem()));
  if (!b || PEM_write_bio_X509(b.get(), c) != 1) return "";
  return BioText(b.get());
}

std::string KeyPem(EVP_PKEY* k) {
  ssl::Bio b(BIO_new(BIO_s_mem()));
  if (!b || PEM_write_bio_PrivateKey(b.get(), k, nullptr, nullptr, 0, nullptr, nullptr) != 1) {
    return "";
  }
  return BioText(b.get());
}

bool AddExt(X509* cert, X509* issuer, int nid, const char* value) {
  X509V3_CTX ctx;
  X509V3_set_ctx_nodb(&ctx);
  X509V3_set_ctx(&ctx, issuer, cert, nullptr, nullptr, 0);
  X509_EXTENSION* ext = X509V3_EXT_conf_nid(nullptr, &ctx, nid, value);
  if (ext == nullptr) return false;
  const bool ok = X509_add_ext(cert, ext, -1) == 1;
  X509_EXTENSION_free(ext);
  return ok;
}

// A certificate for `key` with `subject`, signed by `issuer_key` (self-signed
// when `issuer` is null), valid from a minute ago for `days`.
Status MakeCert(EVP_PKEY* key, X509_NAME* subject, X509* issuer, EVP_PKEY* issuer_key, int days,
                bool ca, ssl::Cert* out) {
  ssl::Cert c(X509_new());
  if (!c) return Status::Internal("X509_new: " + ssl::LastError());
  unsigned char serial[16];
  if (RAND_bytes(serial, sizeof(serial)) != 1) return Status::Internal(ssl::LastError());
  serial[0] &= 0x7f;  // positive
  BIGNUM* bn = BN_bin2bn(serial, sizeof(serial), nullptr);
  const bool serial_ok = bn != nullptr && BN_to_ASN1_INTEGER(bn, X509_get_serialNumber(c.get()));
  BN_free(bn);
  X509* self = issuer != nullptr ? issuer : c.get();
  const bool ok =
      serial_ok && X509_set_version(c.get(), 2) == 1 &&
      X509_gmtime_adj(X509_getm_notBefore(c.get()), -60) != nullptr &&
      X509_gmtime_adj(X509_getm_notAfter(c.get()), long(days) * 86400L) != nullptr &&
      X509_set_subject_name(c.get(), subject) == 1 &&
      X509_set_issuer_name(c.get(), X509_get_subject_name(self)) == 1 &&
      X509_set_pubkey(c.get(), key) == 1 &&
      AddExt(c.get(), self, NID_basic_constraints, ca ? "critical,CA:TRUE" : "critical,CA:FALSE") &&
      // The CA also signs the governance and permissions documents
      // (S/MIME: digitalSignature).
      AddExt(c.get(), self, NID_key_usage,
             ca ? "critical,keyCertSign,cRLSign,digitalSignature" : "critical,digitalSignature") &&
      AddExt(c.get(), self, NID_subject_key_identifier, "hash") &&
      (ca || AddExt(c.get(), self, NID_authority_key_identifier, "keyid:always")) &&
      X509_sign(c.get(), issuer_key, EVP_sha256()) > 0;
  if (!ok) return Status::Internal("cannot make a certificate: " + ssl::LastError());
  *out = std::move(c);
  return Status::Ok();
}

ssl::Key NewKey() { return ssl::Key(EVP_EC_gen("P-256")); }

// `xml` signed by the CA as S/MIME (multipart/signed, clear text), as
// `openssl smime -sign -text` makes it.
Status SignSmime(const std::string& xml, X509* ca, EVP_PKEY* ca_key, std::string* out) {
  ssl::Bio in(BIO_new_mem_buf(xml.data(), int(xml.size())));
  const int flags = PKCS7_DETACHED | PKCS7_TEXT | PKCS7_STREAM;
  ssl::P7 p7(in ? PKCS7_sign(ca, ca_key, nullptr, in.get(), flags) : nullptr);
  if (!p7) return Status::Internal("PKCS7_sign: " + ssl::LastError());
  ssl::Bio o(BIO_new(BIO_s_mem()));
  ssl::Bio in2(BIO_new_mem_buf(xml.data(), int(xml.size())));
  if (!o || !in2 || SMIME_write_PKCS7(o.get(), p7.get(), in2.get(), flags) != 1) {
    return Status::Internal("SMIME_write_PKCS7: " + ssl::LastError());
  }
  *out = BioText(o.get());
  return Status::Ok();
}

// "YYYY-MM-DDThh:mm:ss" of `t` (UTC).
std::string IsoTime(std::time_t t) {
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%S", &tm);
  return buf;
}

Status MakeDir(const fs::path& p, mode_t mode) {
  std::error_code ec;
  fs::create_directories(p, ec);
  if (ec) return Status::IoError("cannot create '" + p.string() + "': " + ec.message());
  ::chmod(p.c_str(), mode);
  return Status::Ok();
}

}  // namespace

Status InitSecurityDir(const std::string& dir_in, const InitOptions& opt) {
  if (dir_in.empty()) return Status::InvalidArgument("security init: no directory given");
  if (opt.ca_days < 1 || opt.identity_days < 1 || opt.ca_days > 36500 ||
      opt.identity_days > 36500) {
    return Status::InvalidArgument("security init: validity must be 1..36500 days");
  }
  const fs::path dir = fs::path(dir_in);
  const fs::path ca_dir = dir / "ca";
  const std::string ca_cert_path = (ca_dir / "cert.pem").string();
  const std::string ca_key_path = (ca_dir / "key.pem").string();
  std::error_code ec;
  const bool has_ca = fs::exists(ca_cert_path, ec);
  if (has_ca && !opt.reuse_ca && !opt.force) {
    return Status::InvalidArgument(
        "security init: '" + ca_cert_path +
        "' exists (--reuse-ca issues new identities and documents under it, --force makes a "
        "new CA: every process then needs the new directory)");
  }
  NAVSAFE_RETURN_IF_ERROR(MakeDir(dir, 0755));
  NAVSAFE_RETURN_IF_ERROR(MakeDir(ca_dir, 0700));

  // The CA: reused or new.
  ssl::Cert ca;
  ssl::Key ca_key;
  if (opt.reuse_ca) {
    ca = ssl::ReadCert(ca_cert_path);
    if (!ca)
      return Status::Corrupt("security init --reuse-ca: '" + ca_cert_path +
                             "' is not a PEM certificate");
    ca_key = ssl::ReadKey(ca_key_path);
    if (!ca_key) {
      return Status::Corrupt("security init --reuse-ca: '" + ca_key_path +
                             "' is not a PEM private key");
    }
    if (X509_check_private_key(ca.get(), ca_key.get()) != 1) {
      return Status::Corrupt("security init --reuse-ca: '" + ca_key_path + "' is not the key of '" +
                             ca_cert_path + "'");
    }
  } else {
    ca_key = NewKey();
    if (!ca_key) return Status::Internal("cannot make an EC key: " + ssl::LastError());
    ssl::Name name = ssl::SubjectName("ca", "navsafe CA");
    NAVSAFE_RETURN_IF_ERROR(
        MakeCert(ca_key.get(), name.get(), nullptr, ca_key.get(), opt.ca_days, true, &ca));
    NAVSAFE_RETURN_IF_ERROR(WriteFileAtomic(ca_key_path, KeyPem(ca_key.get()), 0600));
    NAVSAFE_RETURN_IF_ERROR(WriteFileAtomic(ca_cert_path, CertPem(ca.get()), 0644));
  }

  // One identity per role.
  for (Role r : AllRoles()) {
    const fs::path rd = dir / RoleName(r);
    NAVSAFE_RETURN_IF_ERROR(MakeDir(rd, 0700));
    ssl::Key key = NewKey();
    if (!key) return Status::Internal("cannot make an EC key: " + ssl::LastError());
    ssl::Name name = ssl::SubjectNameOf(r);
    ssl::Cert cert;
    NAVSAFE_RETURN_IF_ERROR(
        MakeCert(key.get(), name.get(), ca.get(), ca_key.get(), opt.identity_days, false, &cert));
    NAVSAFE_RETURN_IF_ERROR(WriteFileAtomic((rd / "key.pem").string(), KeyPem(key.get()), 0600));
    NAVSAFE_RETURN_IF_ERROR(WriteFileAtomic((rd / "cert.pem").string(), CertPem(cert.get()), 0644));
  }

  // The documents: plain XML to read, S/MIME to use. The grants start a
  // day early: Fast DDS reads their times as local time.
  const std::time_t now = std::time(nullptr);
  const std::string gov = GovernanceXml();
  const std::string perm =
      PermissionsXml(IsoTime(now - 86400), IsoTime(now + std::time_t(opt.identity_days) * 86400));
  std::string gov_signed, perm_signed;
  NAVSAFE_RETURN_IF_ERROR(SignSmime(gov, ca.get(), ca_key.get(), &gov_signed));
  NAVSAFE_RETURN_IF_ERROR(SignSmime(perm, ca.get(), ca_key.get(), &perm_signed));
  NAVSAFE_RETURN_IF_ERROR(WriteFileAtomic((dir / "governance.xml").string(), gov, 0644));
  NAVSAFE_RETURN_IF_ERROR(WriteFileAtomic((dir / "permissions.xml").string(), perm, 0644));
  NAVSAFE_RETURN_IF_ERROR(WriteFileAtomic((dir / "governance.p7s").string(), gov_signed, 0644));
  NAVSAFE_RETURN_IF_ERROR(WriteFileAtomic((dir / "permissions.p7s").string(), perm_signed, 0644));

  // What was written must pass the check every process makes.
  for (Role r : AllRoles()) NAVSAFE_RETURN_IF_ERROR(CheckSecurityFiles(dir.string(), r));
  return Status::Ok();
}

}  // namespace dds
}  // namespace navsafe
