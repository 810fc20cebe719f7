"""Built-in stage plugins of ace-bt, each loaded through the "ace_bt" entry points."""
