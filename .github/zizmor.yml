# zizmor (workflow security lint, run offline by .ci/run). Actions are pinned to release tags:
# the commit hashes a hash pin needs cannot be resolved on the offline build machine, so tag
# pins are the policy until a maintainer with network access pins them (e.g. with pinact).
rules:
  unpinned-uses:
    config:
      policies:
        "*": ref-pin
