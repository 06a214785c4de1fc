#!/usr/bin/env bash
# Make a private CA and one certificate per service for Zenoh mutual TLS (access control matches
# the certificates' common names). Private keys are written only into OUT_DIR: never commit them.
#
#   services/deploy/gen_certs.sh OUT_DIR [NAME ...]
#
# NAME defaults to: router mission recorder leader f1 f2 f3 (give the vehicle ids of your mission).
# For each NAME, OUT_DIR/NAME/ gets cert.pem, key.pem and a copy of the CA certificate ca.pem, so a
# container mounts only its own folder. The router's certificate is valid for the host names in
# ROUTER_HOSTS (default "router localhost") and the addresses in ROUTER_IPS (default "127.0.0.1").
# An existing CA in OUT_DIR/ca/ is reused, so certificates for new vehicles can be added later.
set -euo pipefail

if [[ $# -lt 1 ]]; then
    echo "usage: $0 OUT_DIR [NAME ...]" >&2
    exit 2
fi
out="$1"
shift
names=("$@")
if [[ ${#names[@]} -eq 0 ]]; then
    names=(router mission recorder leader f1 f2 f3)
fi
days="${CERT_DAYS:-365}"
router_hosts="${ROUTER_HOSTS:-router localhost}"
router_ips="${ROUTER_IPS:-127.0.0.1}"

umask 077
mkdir -p "$out/ca"
ca_key="$out/ca/key.pem"
ca_cert="$out/ca/cert.pem"
if [[ ! -f "$ca_key" ]]; then
    openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$ca_key" 2>/dev/null
    openssl req -x509 -new -key "$ca_key" -sha256 -days "$days" -subj "/CN=auvsim-ca" \
        -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign" \
        -out "$ca_cert"
fi

for name in "${names[@]}"; do
    if [[ ! "$name" =~ ^[A-Za-z0-9_-]+$ ]]; then
        echo "$0: $name is not a valid service name (letters, digits, '-', '_')" >&2
        exit 2
    fi
    dir="$out/$name"
    mkdir -p "$dir"
    ext="$dir/ext.cnf"
    if [[ "$name" == router ]]; then
        san=""
        for h in $router_hosts; do san+="DNS:$h,"; done
        for ip in $router_ips; do san+="IP:$ip,"; done
        usage="serverAuth"
    else
        # Clients present their certificate to the router; the name is also a SAN for tools that check it.
        san="DNS:$name,"
        usage="clientAuth"
    fi
    {
        echo "basicConstraints=critical,CA:FALSE"
        echo "keyUsage=critical,digitalSignature"
        echo "extendedKeyUsage=$usage"
        echo "subjectAltName=${san%,}"
    } > "$ext"
    openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$dir/key.pem" 2>/dev/null
    openssl req -new -key "$dir/key.pem" -subj "/CN=$name" -out "$dir/req.csr"
    openssl x509 -req -in "$dir/req.csr" -CA "$ca_cert" -CAkey "$ca_key" -CAcreateserial -sha256 \
        -days "$days" -extfile "$ext" -out "$dir/cert.pem" 2>/dev/null
    cp "$ca_cert" "$dir/ca.pem"
    rm -f "$dir/req.csr" "$ext"
    # The key stays readable by its owner only: build the image with --build-arg AUVSIM_UID=$(id -u)
    # so that the services run as that owner (see services/docker/Dockerfile).
    chmod 600 "$dir/key.pem"
    chmod 644 "$dir/cert.pem" "$dir/ca.pem"
    chmod 755 "$dir"
done
chmod 755 "$out"
echo "certificates for ${names[*]} in $out (CA: $ca_cert)"
