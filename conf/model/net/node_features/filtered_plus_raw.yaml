# +NVM: node features [H_conv * V, H_conv] (the interaction output also unfiltered by V).
# complement: true reads the paper's "not recognised by the visual matrix" as [H_conv * V, H_conv * (1 - V)].
_target_: gava_lab.modules.vision.FilteredPlusRawNodes
complement: false
