#!/usr/bin/env bash
# TEST MATERIAL ONLY: creates a throw-away PKI for the DDS Security profile of goniobias in OUTDIR:
# one CA (ECDSA P-256; identity CA and permissions CA at once), identities for the service, sensors
# A and B and a consumer, an expired sensor-A certificate and a sensor-A certificate from a foreign
# CA (both must be refused), and the governance and permissions documents (deploy/security/*.in)
# S/MIME-signed by the CA. Fresh keys every run; the keys are unencrypted. A real deployment
# follows the operator steps of docs/security.md instead.
# Usage: scripts/make-test-pki.sh OUTDIR [--domains MIN MAX]   (default domains 0 232)
set -euo pipefail
if [[ $# -lt 1 || "$1" == "-h" || "$1" == "--help" ]]; then
  sed -n '2,8p' "$0" | sed 's/^# \{0,1\}//'
  [[ $# -lt 1 ]] && exit 2
  exit 0
fi
root=$(cd "$(dirname "$0")/.." && pwd)
out=$1
shift
domain_min=0
domain_max=232
if [[ "${1:-}" == "--domains" ]]; then
  domain_min=$2
  domain_max=$3
fi
command -v openssl >/dev/null || { echo "make-test-pki: openssl not found (apt-get install openssl)" >&2; exit 1; }
mkdir -p "$out"
out=$(cd "$out" && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# A CA: key + self-signed certificate (10 years). digitalSignature because the same CA signs
# governance and permissions: S/MIME verification (OpenSSL, and so Fast DDS) refuses a signer
# certificate without it ("unsuitable certificate purpose").
make_ca() { # name subject
  openssl ecparam -name prime256v1 -genkey -noout -out "$out/$1_key.pem" 2>/dev/null
  openssl req -x509 -new -key "$out/$1_key.pem" -subj "$2" -days 3650 -sha256 \
    -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign,digitalSignature" \
    -out "$out/$1_cert.pem" 2>/dev/null
}

# An identity: key, CSR, certificate signed by CA `ca` with `openssl ca`, which (unlike x509 -req)
# takes explicit start and end dates, so that an already expired certificate can be made.
sign_identity() { # name subject ca startdate enddate
  local name=$1 subject=$2 ca=$3 start=$4 end=$5 db="$tmp/db_$3"
  mkdir -p "$db/new"
  [[ -f "$db/index.txt" ]] || { : >"$db/index.txt"; openssl rand -hex 8 >"$db/serial"; }
  cat >"$db/ca.cnf" <<CNF
[ ca ]
default_ca = test_ca
[ test_ca ]
database = $db/index.txt
serial = $db/serial
new_certs_dir = $db/new
certificate = $out/${ca}_cert.pem
private_key = $out/${ca}_key.pem
default_md = sha256
policy = policy_any
unique_subject = no
copy_extensions = none
x509_extensions = identity_ext
[ policy_any ]
commonName = supplied
organizationName = optional
[ identity_ext ]
basicConstraints = CA:FALSE
keyUsage = critical, digitalSignature, keyAgreement
CNF
  openssl ecparam -name prime256v1 -genkey -noout -out "$out/${name}_key.pem" 2>/dev/null
  openssl req -new -key "$out/${name}_key.pem" -subj "$subject" -out "$tmp/$name.csr" 2>/dev/null
  openssl ca -batch -config "$db/ca.cnf" -startdate "$start" -enddate "$end" -notext \
    -in "$tmp/$name.csr" -out "$out/${name}_cert.pem" 2>/dev/null
}

# The subject as the permissions document must spell it: RFC 2253, in the order openssl prints.
subject_of() { openssl x509 -in "$out/$1_cert.pem" -noout -subject -nameopt RFC2253 | sed 's/^subject=//'; }

fill() { # template name subject [sensor]
  sed -e "s|@NAME@|$2|g" -e "s|@SUBJECT@|$3|g" -e "s|@SENSOR@|${4:-}|g" \
      -e "s|@DOMAIN_MIN@|$domain_min|g" -e "s|@DOMAIN_MAX@|$domain_max|g" \
      -e "s|@NOT_BEFORE@|2020-01-01T00:00:00|g" -e "s|@NOT_AFTER@|2036-01-01T00:00:00|g" "$1"
}

smime_sign() { # in out
  openssl smime -sign -in "$1" -text -out "$2" -signer "$out/ca_cert.pem" -inkey "$out/ca_key.pem" \
    -nodetach 2>/dev/null
}

now_start=$(date -u -d '-1 day' +%Y%m%d%H%M%SZ)
now_end=$(date -u -d '+825 days' +%Y%m%d%H%M%SZ)
make_ca ca "/O=goniobias test/CN=goniobias test CA"
make_ca foreign_ca "/O=someone else/CN=foreign test CA"
sign_identity service "/O=goniobias test/CN=goniobias-service" ca "$now_start" "$now_end"
sign_identity sensor_A "/O=goniobias test/CN=sensor-A" ca "$now_start" "$now_end"
sign_identity sensor_B "/O=goniobias test/CN=sensor-B" ca "$now_start" "$now_end"
sign_identity consumer "/O=goniobias test/CN=goniobias-consumer" ca "$now_start" "$now_end"
# Refused identities: same subject as sensor A, but expired, or issued by another CA.
sign_identity sensor_A_expired "/O=goniobias test/CN=sensor-A" ca 20200101000000Z 20200201000000Z
sign_identity sensor_A_foreign "/O=goniobias test/CN=sensor-A" foreign_ca "$now_start" "$now_end"

tpl="$root/deploy/security"
grants=$(fill "$tpl/grant_service.xml.in" service "$(subject_of service)"
  fill "$tpl/grant_sensor.xml.in" sensor_A "$(subject_of sensor_A)" A
  fill "$tpl/grant_sensor.xml.in" sensor_B "$(subject_of sensor_B)" B
  fill "$tpl/grant_consumer.xml.in" consumer "$(subject_of consumer)")
fill "$tpl/governance.xml.in" governance "" >"$out/governance.xml"
awk -v grants="$grants" '{ if ($0 == "@GRANTS@") print grants; else print }' \
  "$tpl/permissions.xml.in" >"$out/permissions.xml"
xmllint --noout "$out/governance.xml" "$out/permissions.xml"
smime_sign "$out/governance.xml" "$out/governance.p7s"
smime_sign "$out/permissions.xml" "$out/permissions.p7s"
# Check what Fast DDS will check, so that a broken PKI fails here with OpenSSL's reason rather than
# later with "cannot create participant".
for doc in governance permissions; do
  openssl smime -verify -in "$out/$doc.p7s" -CAfile "$out/ca_cert.pem" -text -out /dev/null 2>"$tmp/verify" ||
    { echo "make-test-pki: $doc.p7s does not verify: $(cat "$tmp/verify")" >&2; exit 1; }
done
for id in service sensor_A sensor_B consumer; do
  openssl verify -CAfile "$out/ca_cert.pem" "$out/${id}_cert.pem" >/dev/null
done
chmod 600 "$out"/*_key.pem
echo "make-test-pki: test PKI in $out (identities: service sensor_A sensor_B consumer;" \
  "refused: sensor_A_expired sensor_A_foreign)"
