// OpenSSL (libcrypto 3) helpers of security.cpp and security_pki.cpp:
// owning pointers, the role subjects, PEM reading, verification.
// Internal to navsafe::idl.
#pragma once

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>
#include <openssl/x509_vfy.h>

#include <cstdio>
#include <memory>
#include <string>

#include "navsafe/idl/security.h"

namespace navsafe {
namespace dds {
namespace ssl {

struct Free {
  void operator()(X509* p) const { X509_free(p); }
  void operator()(X509_NAME* p) const { X509_NAME_free(p); }
  void operator()(EVP_PKEY* p) const { EVP_PKEY_free(p); }
  void operator()(BIO* p) const { BIO_free(p); }
  void operator()(PKCS7* p) const { PKCS7_free(p); }
  void operator()(X509_STORE* p) const { X509_STORE_free(p); }
  void operator()(X509_STORE_CTX* p) const { X509_STORE_CTX_free(p); }
};
using Cert = std::unique_ptr<X509, Free>;
using Name = std::unique_ptr<X509_NAME, Free>;
using Key = std::unique_ptr<EVP_PKEY, Free>;
using Bio = std::unique_ptr<BIO, Free>;
using P7 = std::unique_ptr<PKCS7, Free>;
using Store = std::unique_ptr<X509_STORE, Free>;
using StoreCtx = std::unique_ptr<X509_STORE_CTX, Free>;

// The last OpenSSL error as text (and the queue cleared).
inline std::string LastError() {
  const unsigned long e = ERR_get_error();
  ERR_clear_error();
  if (e == 0) return "unknown OpenSSL error";
  char buf[256];
  ERR_error_string_n(e, buf, sizeof(buf));
  return buf;
}

// Builds a subject O=navsafe, OU=<ou>, CN=<cn> (UTF-8 strings). The
// certificates and the role lookup use this one builder, so the DER (whose
// SHA-256 makes the GUID prefix) is the same on both sides.
inline Name SubjectName(const std::string& ou, const std::string& cn) {
  Name n(X509_NAME_new());
  if (!n) return n;
  const auto add = [&](const char* field, const std::string& v) {
    return X509_NAME_add_entry_by_txt(n.get(), field, MBSTRING_UTF8,
                                      reinterpret_cast<const unsigned char*>(v.c_str()), -1, -1,
                                      0) == 1;
  };
  if (!add("O", "navsafe") || !add("OU", ou) || !add("CN", cn)) n.reset();
  return n;
}

inline Name SubjectNameOf(Role r) {
  return SubjectName(RoleName(r), std::string("navsafe ") + RoleName(r));
}

// RFC 2253 text, as Fast DDS's PKI-DH prints a certificate's subject.
inline std::string Rfc2253(const X509_NAME* n) {
  Bio b(BIO_new(BIO_s_mem()));
  if (!b) return "";
  X509_NAME_print_ex(b.get(), n, 0, XN_FLAG_RFC2253 & ~ASN1_STRFLGS_ESC_MSB);
  char* data = nullptr;
  const long len = BIO_get_mem_data(b.get(), &data);
  return len > 0 ? std::string(data, size_t(len)) : std::string();
}

inline Cert ReadCert(const std::string& path) {
  Bio b(BIO_new_file(path.c_str(), "r"));
  Cert c(b ? PEM_read_bio_X509(b.get(), nullptr, nullptr, nullptr) : nullptr);
  ERR_clear_error();
  return c;
}

inline Key ReadKey(const std::string& path) {
  Bio b(BIO_new_file(path.c_str(), "r"));
  Key k(b ? PEM_read_bio_PrivateKey(b.get(), nullptr, nullptr, nullptr) : nullptr);
  ERR_clear_error();
  return k;
}

// Empty when `cert` chains to `ca` and both are in their validity period;
// else why not.
inline std::string VerifyCert(X509* ca, X509* cert) {
  Store store(X509_STORE_new());
  StoreCtx ctx(X509_STORE_CTX_new());
  if (!store || !ctx || X509_STORE_add_cert(store.get(), ca) != 1 ||
      X509_STORE_CTX_init(ctx.get(), store.get(), cert, nullptr) != 1) {
    return LastError();
  }
  if (X509_verify_cert(ctx.get()) == 1) return "";
  return X509_verify_cert_error_string(X509_STORE_CTX_get_error(ctx.get()));
}

// Empty when the S/MIME file `path` is signed by `ca` (as Fast DDS's
// Access-Permissions reads it: PKCS7_verify with PKCS7_TEXT); else why not.
inline std::string VerifySmime(X509* ca, const std::string& path) {
  Bio in(BIO_new_file(path.c_str(), "r"));
  if (!in) return "cannot be read";
  BIO* indata = nullptr;
  P7 p7(SMIME_read_PKCS7(in.get(), &indata));
  Bio indata_owner(indata);
  if (!p7) return "not S/MIME (" + LastError() + ")";
  Store store(X509_STORE_new());
  if (!store || X509_STORE_add_cert(store.get(), ca) != 1) return LastError();
  Bio out(BIO_new(BIO_s_mem()));
  if (PKCS7_verify(p7.get(), nullptr, store.get(), indata, out.get(), PKCS7_TEXT) != 1) {
    return "signature check failed (" + LastError() + ")";
  }
  return "";
}

}  // namespace ssl
}  // namespace dds
}  // namespace navsafe
