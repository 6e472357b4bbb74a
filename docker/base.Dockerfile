# The base of the wingswarm image where an image registry is reachable: Debian's own image with
# the runtime packages of the executables, which scripts/docker_swarm.sh derives from their
# shared libraries (ldd, dpkg -S), plus nftables and iproute2. Where no registry is reachable the
# script makes the same base from Debian's archive with mmdebstrap instead.
ARG DEBIAN_IMAGE
FROM ${DEBIAN_IMAGE}
ARG PACKAGES
RUN apt-get update -q \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends ${PACKAGES} \
 && rm -rf /var/lib/apt/lists/*
