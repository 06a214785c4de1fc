# The auvsim image: the package, its vehicle FMUs built at image build time, the shipped missions and
# the Zenoh configurations of services/deploy. One image serves every service of docker-compose.yml
# (recorder, mission, agents); the command is an `auvsim` verb and its options.
#
#   docker build -f services/docker/Dockerfile -t auvform .          (context: the repository root)
#   docker run --rm auvform validate mission/formation_change_acoustic.yaml
#
# RUN --mount needs BuildKit (Docker 23+ by default) or Podman/Buildah. A site's pip configuration
# (index, certificate bundle) reaches `pip install` only as build secrets, never an image layer:
#   --secret id=pip.conf,src=FILE      an INI pip configuration, read as /etc/pip.conf
#   --secret id=pip-cert,src=FILE      a CA bundle, at /run/secrets/pip-cert (name it `cert` in pip.conf)
# services/deploy/check_compose.sh writes both from the machine's own pip configuration.
ARG PYTHON_IMAGE=python:3.11-slim-bookworm

# Build stage: a C compiler for the FMUs, pip for the package. Nothing of it reaches the final image
# but the virtual environment and the FMU cache.
FROM ${PYTHON_IMAGE} AS build
RUN apt-get update \
    && apt-get install -y --no-install-recommends gcc libc6-dev \
    && rm -rf /var/lib/apt/lists/*
RUN python -m venv /opt/venv
ENV PATH=/opt/venv/bin:$PATH \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    AUVFORM_CACHE_DIR=/opt/auvform/fmus
WORKDIR /src
COPY pyproject.toml README.md ./
COPY fmus ./fmus
COPY services/auvform ./services/auvform
RUN --mount=type=secret,id=pip.conf,target=/etc/pip.conf \
    --mount=type=secret,id=pip-cert,target=/run/secrets/pip-cert \
    pip install .
# The cache is content-addressed by sources, compiler command and platform: the final stage finds
# these FMUs (FMI 2 and 3) and never needs a compiler. Fail the build if an FMU does not validate. The cache files
# are made private (0600) by the builder; the services run as another user and must read them.
RUN auvsim build-fmus && auvsim build-fmus --fmi 3 \
    && python -c "import sys, fmpy.validation as v, auvform.vehicle as a; \
sys.exit(any(v.validate_fmu(str(a.fmu_path(m, f))) for m in a.MODELS for f in (2, 3)))" \
    && chmod -R a+rX /opt/auvform

FROM ${PYTHON_IMAGE}
# The user the services run as; give your own uid (--build-arg AUVSIM_UID=$(id -u)) so that the
# recorder can write into the mounted runs/ folder and read a certificate key that only you can read.
ARG AUVSIM_UID=1000
COPY --from=build /opt/venv /opt/venv
COPY --from=build /opt/auvform /opt/auvform
ENV PATH=/opt/venv/bin:$PATH \
    AUVFORM_CACHE_DIR=/opt/auvform/fmus \
    PYTHONUNBUFFERED=1
WORKDIR /app
COPY mission ./mission
COPY services/deploy/zenoh ./deploy/zenoh
RUN useradd --uid "${AUVSIM_UID}" --user-group --no-create-home --home-dir /app auvsim \
    && mkdir -p /runs && chown auvsim:auvsim /runs
USER auvsim
ENTRYPOINT ["auvsim"]
CMD ["--help"]
