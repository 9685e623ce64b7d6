# Drape in a container: `drape serve` on port 8080 with the viewer, or any other drape
# subcommand (`run`, `health`) as the command. Build from the repository root:
#   docker build -f docker/Dockerfile -t drape .
# Build arguments:
#   BASE    the Debian 12 image both stages start from (a locally made one works as well)
#   PRESET  the CMake preset to build; portable runs on any x86-64, release is tuned for the
#           CPU that builds the image and may not run elsewhere

ARG BASE=debian:bookworm

# ---- build: the compiler, the header-only libraries and the viewer's npm packages ----
FROM ${BASE} AS build
ARG PRESET=portable
WORKDIR /src
# The install script and what it reads come first, so that the apt and npm layer stays cached
# while only the sources change.
COPY scripts/install.sh scripts/debian-packages.txt scripts/
COPY web/package.json web/package-lock.json web/.npmrc web/
RUN bash scripts/install.sh run
# The build tree is the README's: build/${PRESET}/server/app/drape.
COPY CMakeLists.txt CMakePresets.json ./
COPY cmake/ cmake/
COPY server/ server/
RUN cmake --preset ${PRESET} && cmake --build --preset ${PRESET}
RUN install -D -m 0755 build/${PRESET}/server/app/drape /out/drape

# ---- runtime: the program, the viewer's files and the scenes, nothing else ----
FROM ${BASE}
# Nothing to install: drape uses only header-only libraries, so it needs just libc and libstdc++,
# which the base has (the container test checks with ldd).
# A system user with fixed ids, so that orchestrators can check `runAsNonRoot` from USER.
RUN groupadd --system --gid 999 drape \
 && useradd --system --uid 999 --gid drape --no-create-home --home-dir /nonexistent \
      --shell /usr/sbin/nologin drape
# Only what web/index.html's import map loads, not the whole of node_modules; the files stay
# owned by root, so the server cannot change them.
COPY --from=build /src/web/node_modules/three/build /usr/share/drape/web/node_modules/three/build
COPY --from=build /src/web/node_modules/three/examples/jsm /usr/share/drape/web/node_modules/three/examples/jsm
COPY --from=build /src/web/node_modules/lil-gui/dist /usr/share/drape/web/node_modules/lil-gui/dist
COPY protocol/scenes/ /usr/share/drape/scenes/
COPY web/index.html /usr/share/drape/web/
COPY web/css/ /usr/share/drape/web/css/
COPY web/js/ /usr/share/drape/web/js/
COPY --from=build /out/drape /usr/local/bin/drape

# Listen on every interface of the container (the default, 127.0.0.1, is unreachable from
# outside it); the viewer and the scenes are where the COPY lines above put them.
ENV DRAPE_BIND=0.0.0.0 \
    DRAPE_PORT=8080 \
    DRAPE_WEB=/usr/share/drape/web \
    DRAPE_SCENES=/usr/share/drape/scenes
EXPOSE 8080
LABEL org.opencontainers.image.title="Drape" \
      org.opencontainers.image.description="Drape cloth simulation server with its browser viewer"
USER 999:999
# `drape health` asks 127.0.0.1:$DRAPE_PORT/health, so it follows a changed DRAPE_PORT; no curl
# is needed. The server is up within a second, so a short start period is enough.
HEALTHCHECK --interval=30s --timeout=5s --start-period=10s --retries=3 \
  CMD ["drape", "health", "--quiet"]
# drape handles SIGTERM itself, also as process 1: it closes every client with 1001 (going
# away) and exits 0.
STOPSIGNAL SIGTERM
ENTRYPOINT ["drape"]
CMD ["serve"]
