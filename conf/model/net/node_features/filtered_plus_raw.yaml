# +NVM: node features with the interaction output both filtered by V and not.
# mode: split (default) filters the first half of H_conv's channels and passes the rest as they
# are, so +NVM has exactly GAVA's parameters; mode: concat gives [H_conv * V, H_conv] (2d wide,
# 2,048 more parameters). complement: true uses H_conv * (1 - V), the part V filtered out, for the
# unfiltered part: the paper's "not recognised by the visual matrix" read literally.
_target_: gava_lab.modules.vision.FilteredPlusRawNodes
mode: split
complement: false
