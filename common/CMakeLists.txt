# common/: small libraries more than one component builds on. Added in every configuration (whatever TAO_ONLY
# names), so a component built alone still finds them.
add_subdirectory(toml)
