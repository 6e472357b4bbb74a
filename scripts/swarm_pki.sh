#!/usr/bin/env bash
# The swarm's DDS Security material: a CA, one identity per process, the governance document and
# each participant's permissions, all signed by the CA (OpenSSL 3, EC P-256, ECDSA-SHA256).
#
#   swarm_pki.sh create  --out DIR --planes N [--days D | --minutes M] [--swarm NAME] [--force]
#   swarm_pki.sh add     --out DIR --plane I          (identity + permissions of agent I, rc_gateway I)
#   swarm_pki.sh add     --out DIR --name NAME --role ROLE   (ROLE: recorder, mocap_gateway, sim_world)
#   swarm_pki.sh revoke  --out DIR --name NAME        (certificate revoked: DIR/crl.pem grows)
#   swarm_pki.sh renew   --out DIR [--days D]         (every permissions document signed anew)
#   swarm_pki.sh check   --out DIR                    (every signature verified, expiry dates listed)
#
# Layout of DIR (what `--secure DIR` of every wingswarm program reads):
#   ca.pem, crl.pem              the CA's certificate and revocation list (public, 0644)
#   governance.xml, .p7s         what the domain protects (signed)
#   NAME/cert.pem                identity certificate of participant NAME (0644)
#   NAME/key.pem                 its private key (0600)
#   NAME/permissions.xml, .p7s   what NAME may publish and read, per topic and partition (signed)
#   ca/                          the CA's key (0600) and its database: keep this folder offline
# Names: agentI and rc_gatewayI per plane, mocap_gateway, sim_world, recorder (read-only tools).
#
# Access control works on topics and partitions: every writer of plane I is in partition "planeI"
# (the readers that act on a plane read only that partition), sim_world writes in "world" and the
# gateway in "mocap". So agent I may write plans, commands and status only as plane I, and
# rc_gateway I may read commands of plane I only; the recorder reads everything, writes nothing.
set -euo pipefail

usage() { sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }
die() { echo "swarm_pki: $*" >&2; exit 1; }

cmd=${1:-}; [ -n "$cmd" ] || usage; shift
out="" planes="" days=365 minutes="" swarm="WingSwarm" force=0 plane="" name="" role=""
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out=${2:?--out needs a folder}; shift 2 ;;
    --planes) planes=${2:?}; shift 2 ;;
    --plane) plane=${2:?}; shift 2 ;;
    --days) days=${2:?}; shift 2 ;;
    --minutes) minutes=${2:?}; shift 2 ;;  # short-lived identities (tests of expiry)
    --swarm) swarm=${2:?}; shift 2 ;;
    --name) name=${2:?}; shift 2 ;;
    --role) role=${2:?}; shift 2 ;;
    --force) force=1; shift ;;
    -h|--help) usage ;;
    *) die "unknown argument '$1' (see --help)" ;;
  esac
done
[ -n "$out" ] || die "--out DIR is required"
is_count() { [[ "$1" =~ ^[1-9][0-9]{0,2}$ ]]; }
is_count "$days" || die "--days '$days' is not a whole number of days (1..999)"
[ -z "$minutes" ] || is_count "$minutes" || die "--minutes '$minutes' is not a whole number (1..999)"
# The end of validity of identities and permissions issued now.
if [ -n "$minutes" ]; then validity="$minutes minutes"; else validity="$days days"; fi
until_expr="+$validity"
[[ "$swarm" =~ ^[A-Za-z0-9_-]{1,40}$ ]] || die "--swarm '$swarm': letters, digits, _ and - only"
command -v openssl >/dev/null || die "openssl is not installed (scripts/setup.sh installs it)"

topic() { echo "rt/wingswarm/$1"; }
ca_dir() { echo "$out/ca"; }

# The CA's openssl configuration: `openssl ca` keeps an index, so that revocation has a record.
write_ca_config() {
  local d; d=$(ca_dir)
  cat >"$d/openssl.cnf" <<EOF
[ ca ]
default_ca = swarm
[ swarm ]
dir = $d
database = \$dir/index.txt
serial = \$dir/serial
crlnumber = \$dir/crlnumber
new_certs_dir = \$dir/issued
certificate = \$dir/ca_cert.pem
private_key = \$dir/ca_key.pem
default_md = sha256
default_crl_days = $days
policy = anything
unique_subject = no
copy_extensions = none
[ anything ]
commonName = supplied
organizationName = supplied
[ req ]
distinguished_name = dn
prompt = no
[ dn ]
[ ca_ext ]
basicConstraints = critical, CA:TRUE
# digitalSignature: the CA also signs governance and permissions (S/MIME); without it Fast DDS
# refuses them and says only that the participant could not be created.
keyUsage = critical, keyCertSign, cRLSign, digitalSignature
subjectKeyIdentifier = hash
[ identity_ext ]
basicConstraints = critical, CA:FALSE
keyUsage = critical, digitalSignature, keyAgreement
subjectKeyIdentifier = hash
authorityKeyIdentifier = keyid
EOF
}

subject_of() { echo "/O=$swarm/CN=$1"; }
# As Fast DDS compares it: RFC 2253, most specific first.
rfc2253_of() {
  openssl x509 -in "$out/$1/cert.pem" -noout -subject -nameopt RFC2253 | sed 's/^subject=//'
}

make_ca() {
  local d; d=$(ca_dir)
  mkdir -p "$d/issued"
  chmod 0700 "$d"
  : >"$d/index.txt"
  echo 1000 >"$d/serial"
  echo 1000 >"$d/crlnumber"
  write_ca_config
  (umask 077; openssl ecparam -name prime256v1 -genkey -noout -out "$d/ca_key.pem")
  openssl req -new -x509 -config "$d/openssl.cnf" -extensions ca_ext -key "$d/ca_key.pem" \
    -subj "/O=$swarm/CN=$swarm swarm CA" -days "$days" -sha256 -out "$d/ca_cert.pem" 2>/dev/null
  install -m 0644 "$d/ca_cert.pem" "$out/ca.pem"
  make_crl
}

make_crl() {
  local d; d=$(ca_dir)
  openssl ca -batch -config "$d/openssl.cnf" -gencrl -out "$d/crl.pem" 2>/dev/null
  install -m 0644 "$d/crl.pem" "$out/crl.pem"
}

make_identity() {  # name
  local d n=$1; d=$(ca_dir)
  [[ "$n" =~ ^[a-z_]+[0-9]*$ ]] || die "identity name '$n' is not of the form role[number]"
  if [ -e "$out/$n/cert.pem" ] && [ "$force" -ne 1 ]; then
    die "$out/$n already holds an identity; --force replaces it"
  fi
  mkdir -p "$out/$n"
  (umask 077; openssl ecparam -name prime256v1 -genkey -noout -out "$out/$n/key.pem")
  chmod 0600 "$out/$n/key.pem"
  openssl req -new -config "$d/openssl.cnf" -key "$out/$n/key.pem" -subj "$(subject_of "$n")" \
    -out "$out/$n/request.csr" 2>/dev/null
  openssl ca -batch -config "$d/openssl.cnf" -extensions identity_ext \
    -enddate "$(date -u +%Y%m%d%H%M%SZ -d "$until_expr")" -notext -in "$out/$n/request.csr" -out "$out/$n/cert.pem" 2>/dev/null \
    || die "the CA could not sign $n's certificate"
  rm -f "$out/$n/request.csr"
  chmod 0644 "$out/$n/cert.pem"
}

sign() {  # xml file -> .p7s beside it
  local d; d=$(ca_dir)
  openssl smime -sign -text -in "$1" -out "${1%.xml}.p7s" -signer "$d/ca_cert.pem" \
    -inkey "$d/ca_key.pem"
  chmod 0644 "$1" "${1%.xml}.p7s"
}

domains_xml='<domains><id_range><min>0</min><max>232</max></id_range></domains>'

write_governance() {
  local f="$out/governance.xml"
  rule() {  # topic read_ac data_protection
    cat <<EOF
        <topic_rule>
          <topic_expression>$1</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>false</enable_liveliness_protection>
          <enable_read_access_control>$2</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>SIGN</metadata_protection_kind>
          <data_protection_kind>$3</data_protection_kind>
        </topic_rule>
EOF
  }
  {
    cat <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<!-- The $swarm swarm's governance: only authenticated participants join; discovery is encrypted;
     every topic is read- and write-access controlled, its payload encrypted and its submessages
     signed. Topics not named here fall under the last rule. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      $domains_xml
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>SIGN</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
EOF
    # Every payload encrypted (AES-GCM), which signs it too. Why not SIGN (GMAC only) for plans and
    # status: Fast DDS 2.9.1 fails to check GMAC-only payloads of some sizes (every clock sample
    # was refused in our tests), and encrypting costs little more.
    for t in command state trajectory status rc_link_health clock; do
      rule "$(topic "$t")" true ENCRYPT
    done
    rule "*" true ENCRYPT
    cat <<EOF
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF
  } >"$f"
  sign "$f"
}

# What each role may do: "publish topics|partitions;subscribe topics|partitions" (space-separated).
grants_of() {  # name
  local n=$1 i
  case "$n" in
    agent[0-9]*)
      i=${n#agent}
      echo "$(topic trajectory) $(topic command) $(topic status)|plane$i;$(topic state) $(topic trajectory) $(topic clock)|*" ;;
    rc_gateway[0-9]*)
      i=${n#rc_gateway}
      echo "$(topic rc_link_health)|plane$i;$(topic command)|plane$i" ;;
    sim_world*)
      echo "$(topic state) $(topic clock)|world;$(topic command) $(topic status) $(topic trajectory) $(topic rc_link_health)|*" ;;
    mocap_gateway*)
      echo "$(topic state)|mocap;|" ;;
    recorder*)
      echo "|;*|*" ;;
    *) die "no role for identity '$n' (agentI, rc_gatewayI, sim_world, mocap_gateway, recorder)" ;;
  esac
}

criteria_xml() {  # element topics partitions
  [ -n "$2" ] || return 0
  local t p
  echo "        <$1>"
  echo "          <topics>"
  for t in $2; do echo "            <topic>$t</topic>"; done
  echo "          </topics>"
  echo "          <partitions>"
  for p in $3; do echo "            <partition>$p</partition>"; done
  echo "          </partitions>"
  echo "        </$1>"
}

write_permissions() {  # name
  local n=$1 g pub sub f="$out/$1/permissions.xml"
  g=$(grants_of "$n")
  pub=${g%%;*}; sub=${g#*;}
  local from to
  from=$(date -u +%Y-%m-%dT%H:%M:%S -d '-1 hour')
  to=$(date -u +%Y-%m-%dT%H:%M:%S -d "$until_expr")
  set -f  # the partition and topic patterns hold '*'
  {
    cat <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="$n">
      <subject_name>$(rfc2253_of "$n")</subject_name>
      <validity>
        <not_before>$from</not_before>
        <not_after>$to</not_after>
      </validity>
      <allow_rule>
        $domains_xml
EOF
    criteria_xml publish "${pub%%|*}" "${pub#*|}"
    criteria_xml subscribe "${sub%%|*}" "${sub#*|}"
    cat <<EOF
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
EOF
  } >"$f"
  set +f
  sign "$f"
}

add_participant() { make_identity "$1"; write_permissions "$1"; }

need_ca() {
  [ -f "$(ca_dir)/ca_key.pem" ] || die "$out has no CA (ca/ca_key.pem); run 'create' first"
  write_ca_config  # --days may differ from the creation's
}

case "$cmd" in
  create)
    is_count "${planes:-x}" || die "--planes N (1..999) is required"
    if [ -e "$out/ca" ] && [ "$force" -ne 1 ]; then
      die "$out already holds a CA; --force makes a new one (every certificate issued by the old one stops working)"
    fi
    [ "$force" -eq 1 ] && rm -rf "$out"
    mkdir -p "$out"
    make_ca
    write_governance
    for ((i = 1; i <= planes; ++i)); do add_participant "agent$i"; add_participant "rc_gateway$i"; done
    for n in sim_world mocap_gateway recorder; do add_participant "$n"; done
    echo "swarm_pki: $out: CA '$swarm', $planes planes, valid $validity" ;;
  add)
    need_ca
    if [ -n "$plane" ]; then
      is_count "$plane" || die "--plane '$plane' is not a plane number"
      add_participant "agent$plane"; add_participant "rc_gateway$plane"
      echo "swarm_pki: added agent$plane and rc_gateway$plane"
    else
      [ -n "$name" ] && [ -n "$role" ] || die "add needs --plane I, or --name NAME --role ROLE"
      [[ "$name" == "$role"* ]] || die "--name '$name' must start with its role '$role'"
      add_participant "$name"; echo "swarm_pki: added $name"
    fi ;;
  revoke)
    need_ca
    [ -f "$out/$name/cert.pem" ] || die "no identity '$name' in $out"
    openssl ca -batch -config "$(ca_dir)/openssl.cnf" -revoke "$out/$name/cert.pem" 2>/dev/null \
      || die "could not revoke $name (already revoked?)"
    make_crl
    echo "swarm_pki: revoked $name; give every participant the new $out/crl.pem" ;;
  renew)
    need_ca
    for f in "$out"/*/permissions.xml; do write_permissions "$(basename "$(dirname "$f")")"; done
    write_governance
    make_crl
    echo "swarm_pki: permissions, governance and CRL signed anew for $validity" ;;
  check)
    [ -f "$out/ca.pem" ] || die "$out has no ca.pem"
    status=0
    for f in "$out/governance.p7s" "$out"/*/permissions.p7s; do
      if ! openssl smime -verify -in "$f" -CAfile "$out/ca.pem" -out /dev/null 2>/dev/null; then
        echo "BAD signature: $f"; status=1
      fi
    done
    for c in "$out"/*/cert.pem; do
      n=$(basename "$(dirname "$c")")
      if openssl verify -CAfile "$out/ca.pem" -crl_check -CRLfile "$out/crl.pem" "$c" >/dev/null 2>&1
      then v=valid; else v=REFUSED; status=1; fi
      printf '%-16s %-8s until %s\n' "$n" "$v" "$(openssl x509 -in "$c" -noout -enddate | cut -d= -f2)"
    done
    exit $status ;;
  *) usage ;;
esac
