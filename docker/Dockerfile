# The wingswarm image: wingswarm-world, wingswarm-agent and the wingswarm tool on a Debian base
# that holds their runtime libraries, nftables and iproute2. scripts/docker_swarm.sh builds the
# base (pulled, or made from Debian packages by mmdebstrap) and stages the context:
#   bin/  the three executables and entrypoint.sh          -> /opt/wingswarm/bin
#   src/  the source tree's config/ and idl/qos/            -> SOURCE_DIR
# The executables carry compiled-in paths into SOURCE_DIR (aircraft file, QoS profiles) and a run
# folder's config.yaml names the aircraft file by its absolute path, so inside the image they lie
# where they lie in the source tree, and the host reads the same run folder after the flight.
ARG BASE_IMAGE
FROM ${BASE_IMAGE}
ARG SOURCE_DIR
# Two layers only: with the vfs storage driver every layer is a full copy of the tree.
COPY src/ ${SOURCE_DIR}/
COPY bin/ /opt/wingswarm/bin/
ENV PATH=/opt/wingswarm/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    WINGSWARM_CONFIG_DIR=${SOURCE_DIR}/config \
    WINGSWARM_QOS_FILE=${SOURCE_DIR}/idl/qos/wingswarm_profiles.xml
ENTRYPOINT ["/opt/wingswarm/bin/entrypoint.sh"]
