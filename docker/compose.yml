# The swarm in containers: wingswarm-world and one wingswarm-agent per plane (here 3), each its
# own container and DDS participant on one user network, UDPv4 only (profile wingswarm.udp; no
# shared memory across containers). Static addresses let each host's loss rules (nftables in its
# own container, NET_ADMIN) tell the world's traffic from the agents'. The run folder is
# mounted at its own path, so the host reads what the containers wrote.
# scripts/docker_swarm.sh sets the environment, and for another number of planes writes a copy of
# this file with one agent service per plane, made from agent1's.
#   WINGSWARM_IMAGE            the project image (docker/Dockerfile)
#   WINGSWARM_RUN              run folder (absolute path on the host)
#   WINGSWARM_CONFIG           scenario file, mounted read-only at its own path: not the run
#                              folder's config.yaml, which the world rewrites as it starts
#   WINGSWARM_EPOCH            swarm time = system clock - epoch [s, integer Unix time]
#   WINGSWARM_NET              first three octets of the network's /24: world .10, agent i .(10 + i)
#   WINGSWARM_AGENT_ADDRESSES  every agent's address in id order, comma-separated
#   WINGSWARM_PKI              DDS Security folder on the host, mounted read-only at /wingswarm-pki
#   WINGSWARM_SECURE           /wingswarm-pki with security on, empty without

x-environment: &environment
  WINGSWARM_RUN: ${WINGSWARM_RUN:?run folder}
  WINGSWARM_CONFIG: ${WINGSWARM_CONFIG:?scenario file}
  WINGSWARM_EPOCH: ${WINGSWARM_EPOCH:?epoch}
  WINGSWARM_PROFILE: wingswarm.udp
  WINGSWARM_WORLD_ADDRESS: ${WINGSWARM_NET:?network}.10
  WINGSWARM_AGENT_ADDRESSES: ${WINGSWARM_AGENT_ADDRESSES:?agent addresses}
  WINGSWARM_SECURE: ${WINGSWARM_SECURE:-}

x-process: &process
  image: ${WINGSWARM_IMAGE:?image}
  volumes:
    - ${WINGSWARM_RUN}:${WINGSWARM_RUN}
    - ${WINGSWARM_CONFIG}:${WINGSWARM_CONFIG}:ro
    - ${WINGSWARM_PKI:?security folder}:/wingswarm-pki:ro
  cap_add: [NET_ADMIN]
  stop_grace_period: 5s

x-agent: &agent
  <<: *process
  command: agent

services:
  world:
    <<: *process
    command: world
    environment: *environment
    networks: {swarm: {ipv4_address: "${WINGSWARM_NET}.10"}}
  agent1:
    <<: *agent
    environment: {<<: *environment, WINGSWARM_ID: "1"}
    networks: {swarm: {ipv4_address: "${WINGSWARM_NET}.11"}}
  agent2:
    <<: *agent
    environment: {<<: *environment, WINGSWARM_ID: "2"}
    networks: {swarm: {ipv4_address: "${WINGSWARM_NET}.12"}}
  agent3:
    <<: *agent
    environment: {<<: *environment, WINGSWARM_ID: "3"}
    networks: {swarm: {ipv4_address: "${WINGSWARM_NET}.13"}}

networks:
  swarm:
    driver: bridge
    ipam:
      config: [{subnet: "${WINGSWARM_NET}.0/24"}]
