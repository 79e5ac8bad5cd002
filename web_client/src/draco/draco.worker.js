// Decodes Draco buffers off the main thread. Messages:
//   { type: 'init', decoderSource, wasmBinary }            -> evaluates npm draco3d's decoder
//   { type: 'decode', id, buffer, request }                -> { type: 'decode', id, result } | { type: 'error', id, error }
// Decoded arrays go back as transferables.

import { decodeDraco, transferables } from './dracoDecode.js';

let modulePending = null;

function init( decoderSource, wasmBinary ) {

	modulePending = new Promise( ( resolve, reject ) => {

		try {

			// draco3d ships a UMD script; evaluated here it defines DracoDecoderModule.
			const factory = new Function( decoderSource + '\n;return DracoDecoderModule;' )();
			factory( { wasmBinary } ).then( resolve, reject );

		} catch ( e ) {

			reject( e );

		}

	} );

}

self.onmessage = async ( event ) => {

	const message = event.data;
	switch ( message.type ) {

		case 'init':
			init( message.decoderSource, message.wasmBinary );
			break;

		case 'decode':
			try {

				const draco = await modulePending;
				const result = decodeDraco( draco, new Uint8Array( message.buffer ), message.request || {} );
				self.postMessage( { type: 'decode', id: message.id, result }, transferables( result ) );

			} catch ( e ) {

				self.postMessage( { type: 'error', id: message.id, error: e && e.message ? e.message : String( e ) } );

			}

			break;

		default:
			self.postMessage( { type: 'error', id: message.id, error: 'draco.worker: unknown message type ' + message.type } );

	}

};
