#include "shard/format.h"

namespace navidrive::shard::format {

Status WriteMessageMetadata(AtomicFile* file, const uint8_t* flatbuffer, int64_t size, int32_t* meta_data_length) {
  const int64_t start = file->position();
  int64_t end = start + 8 + size;
  end = (end + kAlignment - 1) / kAlignment * kAlignment;
  const auto prefixed = static_cast<int32_t>(end - start - 8);  // flatbuffer + padding
  NAVI_RETURN_IF_ERROR(file->Write(&kContinuation, 4));
  NAVI_RETURN_IF_ERROR(file->Write(&prefixed, 4));
  NAVI_RETURN_IF_ERROR(file->Write(flatbuffer, size));
  NAVI_RETURN_IF_ERROR(file->WriteZeros(end - start - 8 - size));
  *meta_data_length = static_cast<int32_t>(end - start);
  return Status::Ok();
}

}  // namespace navidrive::shard::format
